//! Dynamic DAQ: the master allocates DAQ lists, their ODTs and entries, points them at
//! memory, assigns each list to an event and starts them; at every occurrence of the event the
//! slave samples the entries and sends one DTO per ODT: its PID (the absolute ODT number),
//! on a list's first ODT a 4-byte timestamp, then the entries' bytes.
//!
//! Bounded: at most [`MAX_DAQ`] lists, [`MAX_ODT`] ODTs and [`MAX_ENTRIES`] entries in all,
//! fixed arrays, allocation in the standard's order (FREE_DAQ, ALLOC_DAQ, ALLOC_ODT,
//! ALLOC_ODT_ENTRY) or ERR_SEQUENCE, beyond the bounds ERR_MEMORY_OVERFLOW.

use crate::codes::*;
use crate::slave::{byte, u16_at, u32_at};

/// Largest numbers of DAQ lists, ODTs and ODT entries (in all).
pub const MAX_DAQ: usize = 8;
pub const MAX_ODT: usize = 64;
pub const MAX_ENTRIES: usize = 512;
/// Largest ODT entry (bytes).
pub const MAX_ENTRY_SIZE: u8 = 8;
/// Timestamp bytes on a list's first ODT.
pub const TIMESTAMP_LEN: usize = 4;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Entry {
    address: u32,
    ext: u8,
    size: u8,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Odt {
    first_entry: u16,
    entries: u8,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct List {
    first_odt: u8,
    odts: u8,
    event: u16,
    prescaler: u8,
    /// Occurrences of the event since the last sample (for the prescaler).
    count: u8,
    /// SET_DAQ_LIST_MODE's mode byte (timestamp bit 0x10).
    mode: u8,
    selected: bool,
    running: bool,
}

/// Where the allocation stands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Alloc {
    #[default]
    Free,
    Daq,
    Odt,
    Entry,
}

/// Timestamp bit of SET_DAQ_LIST_MODE.
pub const MODE_TIMESTAMP: u8 = 0x10;

/// The DAQ configuration and its running state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Daq {
    lists: [List; MAX_DAQ],
    n_lists: u8,
    odts: [Odt; MAX_ODT],
    n_odts: u8,
    entries: [Entry; MAX_ENTRIES],
    n_entries: u16,
    alloc: Alloc,
    /// SET_DAQ_PTR: list, ODT within it, entry within that.
    ptr: (u16, u8, u8),
}

impl Default for Daq {
    fn default() -> Daq {
        Daq {
            lists: [List::default(); MAX_DAQ],
            n_lists: 0,
            odts: [Odt::default(); MAX_ODT],
            n_odts: 0,
            entries: [Entry::default(); MAX_ENTRIES],
            n_entries: 0,
            alloc: Alloc::Free,
            ptr: (0, 0, 0),
        }
    }
}

impl Daq {
    /// Whether any list is running.
    pub fn running(&self) -> bool {
        self.lists.iter().any(|l| l.running)
    }

    fn list_mut(&mut self, n: u16) -> Result<&mut List, u8> {
        if n >= u16::from(self.n_lists) {
            return Err(ERR_OUT_OF_RANGE);
        }
        self.lists.get_mut(usize::from(n)).ok_or(ERR_OUT_OF_RANGE)
    }

    /// Handles a DAQ command (`cmd[0]` one of the DAQ codes); pushes the positive response's
    /// bytes after the PID through `res`. `None`: not a DAQ command.
    pub fn command(
        &mut self,
        cmd: &[u8],
        events: &[Event],
        res: &mut dyn FnMut(&[u8]),
    ) -> Option<Result<(), u8>> {
        let code = *cmd.first()?;
        let need = |n: usize| {
            if cmd.len() >= n {
                Ok(())
            } else {
                Err(ERR_CMD_SYNTAX)
            }
        };
        let r = (|| -> Result<(), u8> {
            match code {
                FREE_DAQ => {
                    *self = Daq::default();
                    res(&[PID_RES]);
                }
                ALLOC_DAQ => {
                    need(4)?;
                    if self.alloc != Alloc::Free || self.running() {
                        return Err(ERR_SEQUENCE);
                    }
                    let n = u16_at(cmd, 2);
                    if usize::from(n) > MAX_DAQ {
                        return Err(ERR_MEMORY_OVERFLOW);
                    }
                    self.n_lists = n as u8;
                    self.alloc = Alloc::Daq;
                    res(&[PID_RES]);
                }
                ALLOC_ODT => {
                    need(5)?;
                    if !matches!(self.alloc, Alloc::Daq | Alloc::Odt) {
                        return Err(ERR_SEQUENCE);
                    }
                    let count = byte(cmd, 4);
                    let first = self.n_odts;
                    let total = usize::from(first).saturating_add(usize::from(count));
                    if total > MAX_ODT {
                        return Err(ERR_MEMORY_OVERFLOW);
                    }
                    let l = self.list_mut(u16_at(cmd, 2))?;
                    if l.odts != 0 {
                        return Err(ERR_SEQUENCE);
                    }
                    l.first_odt = first;
                    l.odts = count;
                    self.n_odts = total as u8;
                    self.alloc = Alloc::Odt;
                    res(&[PID_RES]);
                }
                ALLOC_ODT_ENTRY => {
                    need(6)?;
                    if !matches!(self.alloc, Alloc::Odt | Alloc::Entry) {
                        return Err(ERR_SEQUENCE);
                    }
                    let (daq, odt, count) = (u16_at(cmd, 2), byte(cmd, 4), byte(cmd, 5));
                    let first = self.n_entries;
                    let total = usize::from(first).saturating_add(usize::from(count));
                    if total > MAX_ENTRIES {
                        return Err(ERR_MEMORY_OVERFLOW);
                    }
                    let l = *self.list_mut(daq)?;
                    if odt >= l.odts {
                        return Err(ERR_OUT_OF_RANGE);
                    }
                    let o = self
                        .odts
                        .get_mut(usize::from(l.first_odt.saturating_add(odt)))
                        .ok_or(ERR_OUT_OF_RANGE)?;
                    if o.entries != 0 {
                        return Err(ERR_SEQUENCE);
                    }
                    o.first_entry = first;
                    o.entries = count;
                    self.n_entries = total as u16;
                    self.alloc = Alloc::Entry;
                    res(&[PID_RES]);
                }
                SET_DAQ_PTR => {
                    need(6)?;
                    let (daq, odt, entry) = (u16_at(cmd, 2), byte(cmd, 4), byte(cmd, 5));
                    let l = *self.list_mut(daq)?;
                    if l.running {
                        return Err(ERR_DAQ_ACTIVE);
                    }
                    let o = self.odt(&l, odt).ok_or(ERR_OUT_OF_RANGE)?;
                    if entry >= o.entries {
                        return Err(ERR_OUT_OF_RANGE);
                    }
                    self.ptr = (daq, odt, entry);
                    res(&[PID_RES]);
                }
                WRITE_DAQ => {
                    need(8)?;
                    let (size, ext, address) = (byte(cmd, 2), byte(cmd, 3), u32_at(cmd, 4));
                    if size == 0 || size > MAX_ENTRY_SIZE || byte(cmd, 1) != 0xFF {
                        return Err(ERR_OUT_OF_RANGE);
                    }
                    let (daq, odt, entry) = self.ptr;
                    let l = *self.list_mut(daq)?;
                    let o = self.odt(&l, odt).ok_or(ERR_OUT_OF_RANGE)?;
                    if entry >= o.entries {
                        return Err(ERR_OUT_OF_RANGE);
                    }
                    let k = usize::from(o.first_entry).saturating_add(usize::from(entry));
                    let e = self.entries.get_mut(k).ok_or(ERR_OUT_OF_RANGE)?;
                    *e = Entry { address, ext, size };
                    self.ptr.2 = entry.saturating_add(1);
                    // The ODT must fit a DTO: PID, timestamp, entries.
                    if self.odt_len(&l, odt) > MAX_DTO_PAYLOAD {
                        *self.entries.get_mut(k).ok_or(ERR_OUT_OF_RANGE)? = Entry::default();
                        return Err(ERR_DAQ_CONFIG);
                    }
                    res(&[PID_RES]);
                }
                SET_DAQ_LIST_MODE => {
                    need(8)?;
                    let (mode, daq, event) = (byte(cmd, 1), u16_at(cmd, 2), u16_at(cmd, 4));
                    if usize::from(event) >= events.len() {
                        return Err(ERR_OUT_OF_RANGE);
                    }
                    let l = self.list_mut(daq)?;
                    l.mode = mode;
                    l.event = event;
                    l.prescaler = byte(cmd, 6).max(1);
                    res(&[PID_RES]);
                }
                START_STOP_DAQ_LIST => {
                    need(4)?;
                    let (mode, daq) = (byte(cmd, 1), u16_at(cmd, 2));
                    let l = self.list_mut(daq)?;
                    match mode {
                        0 => l.running = false,
                        1 => {
                            l.running = true;
                            l.count = 0;
                        }
                        2 => l.selected = true,
                        _ => return Err(ERR_MODE_NOT_VALID),
                    }
                    let first_pid = l.first_odt;
                    res(&[PID_RES, first_pid]);
                }
                START_STOP_SYNCH => {
                    need(2)?;
                    match byte(cmd, 1) {
                        0 => self.lists.iter_mut().for_each(|l| l.running = false),
                        1 => self.lists.iter_mut().filter(|l| l.selected).for_each(|l| {
                            l.running = true;
                            l.count = 0;
                            l.selected = false;
                        }),
                        2 => self.lists.iter_mut().filter(|l| l.selected).for_each(|l| {
                            l.running = false;
                            l.selected = false;
                        }),
                        _ => return Err(ERR_MODE_NOT_VALID),
                    }
                    res(&[PID_RES]);
                }
                GET_DAQ_PROCESSOR_INFO => {
                    // Dynamic configuration, prescaler, timestamps; absolute ODT numbers as
                    // PIDs, no address extension restriction, no optimisation.
                    let props = 0x01 | 0x02 | 0x10;
                    let max = (MAX_DAQ as u16).to_le_bytes();
                    let ev = (events.len() as u16).to_le_bytes();
                    res(&[PID_RES, props, max[0], max[1], ev[0], ev[1], 0, 0x00]);
                }
                GET_DAQ_RESOLUTION_INFO => {
                    // Byte granularity, entries up to 8 bytes, a 4-byte timestamp in µs.
                    let ticks = 1u16.to_le_bytes();
                    res(&[
                        PID_RES,
                        1,
                        MAX_ENTRY_SIZE,
                        1,
                        0,
                        0x04 | TIMESTAMP_UNIT_1US << 4,
                        ticks[0],
                        ticks[1],
                    ]);
                }
                GET_DAQ_EVENT_INFO => {
                    need(4)?;
                    let e = events
                        .get(usize::from(u16_at(cmd, 2)))
                        .ok_or(ERR_OUT_OF_RANGE)?;
                    // DAQ direction, any number of lists, name length (the name is not
                    // uploaded: 0), its cycle in ms.
                    res(&[
                        PID_RES,
                        0x04,
                        EVENT_MAX_DAQ_LIST,
                        0,
                        e.cycle_ms,
                        EVENT_TIME_UNIT_1MS,
                        0,
                    ]);
                }
                _ => return Err(ERR_CMD_UNKNOWN),
            }
            Ok(())
        })();
        Some(r)
    }

    fn odt(&self, l: &List, odt: u8) -> Option<Odt> {
        if odt >= l.odts {
            return None;
        }
        self.odts
            .get(usize::from(l.first_odt.saturating_add(odt)))
            .copied()
    }

    fn odt_len(&self, l: &List, odt: u8) -> usize {
        let Some(o) = self.odt(l, odt) else { return 0 };
        let first = usize::from(o.first_entry);
        let data: usize = self
            .entries
            .get(first..first.saturating_add(usize::from(o.entries)))
            .unwrap_or(&[])
            .iter()
            .map(|e| usize::from(e.size))
            .sum();
        1usize
            .saturating_add(if odt == 0 { TIMESTAMP_LEN } else { 0 })
            .saturating_add(data)
    }

    /// Samples every running list of `event` (honouring its prescaler): one DTO per ODT through
    /// `emit`, each entry read by `read` (a refused read sends zeros).
    pub fn sample(
        &mut self,
        event: u16,
        timestamp_us: u32,
        read: &mut dyn FnMut(u32, u8, &mut [u8]) -> bool,
        emit: &mut dyn FnMut(&[u8]),
    ) {
        for k in 0..usize::from(self.n_lists) {
            let Some(l) = self.lists.get_mut(k) else {
                break;
            };
            if !l.running || l.event != event {
                continue;
            }
            l.count = l.count.saturating_add(1);
            if l.count < l.prescaler {
                continue;
            }
            l.count = 0;
            let l = *l;
            for odt in 0..l.odts {
                let Some(o) = self.odt(&l, odt) else { break };
                let mut dto = [0u8; MAX_DTO_PAYLOAD];
                let mut n = 0usize;
                let mut put = |b: &[u8], dto: &mut [u8; MAX_DTO_PAYLOAD]| {
                    let end = n.saturating_add(b.len());
                    if let Some(d) = dto.get_mut(n..end) {
                        d.copy_from_slice(b);
                        n = end;
                    }
                };
                put(&[l.first_odt.saturating_add(odt)], &mut dto);
                if odt == 0 && l.mode & MODE_TIMESTAMP != 0 {
                    put(&timestamp_us.to_le_bytes(), &mut dto);
                }
                let first = usize::from(o.first_entry);
                let entries = self
                    .entries
                    .get(first..first.saturating_add(usize::from(o.entries)))
                    .unwrap_or(&[]);
                for e in entries {
                    let mut v = [0u8; MAX_ENTRY_SIZE as usize];
                    let Some(b) = v.get_mut(..usize::from(e.size)) else {
                        continue;
                    };
                    if !read(e.address, e.ext, b) {
                        b.fill(0);
                    }
                    put(b, &mut dto);
                }
                emit(dto.get(..n).unwrap_or(&[]));
            }
        }
    }
}

/// Largest DTO (bytes): PID, timestamp and entries.
pub const MAX_DTO_PAYLOAD: usize = 255;
/// Timestamp unit code of 1 µs (GET_DAQ_RESOLUTION_INFO).
pub const TIMESTAMP_UNIT_1US: u8 = 3;

/// DAQ lists an event takes (GET_DAQ_EVENT_INFO): 0xFF, any number.
pub const EVENT_MAX_DAQ_LIST: u8 = 0xFF;
/// Time unit code of an event's cycle: 1 ms.
pub const EVENT_TIME_UNIT_1MS: u8 = 6;

/// An event channel: what makes the slave sample (e.g. the controller's task).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Event {
    pub name: &'static str,
    /// Its cycle (ms).
    pub cycle_ms: u8,
}
