//! Diagnosis: debounced checks and the fault memory.
//!
//! A check reports "bad" or "good" every tick; a [`Debounce`] qualifies a fault after it has
//! been bad for its time and heals it after as long good. A qualified fault enters the
//! [`FaultMemory`] — a bounded list (`heapless`) of records with the reaction taken, how often
//! it occurred, and a freeze frame of the signals at its first occurrence — as a TCU keeps its
//! DTCs for the workshop.

use calibration_map::Gear;
use heapless::Vec;

use crate::io::{Fallback, Fault, Phase};

/// Records the fault memory holds; a further fault is counted in
/// [`FaultMemory::overflowed`] (every fault has its own record, so this takes more faults
/// than there are codes).
pub const FAULT_MEMORY_LEN: usize = 12;

/// Time a check must be good before a qualified fault heals (ms).
pub const HEAL_MS: u32 = 500;

/// A bad/good counter with qualification and healing times.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Debounce {
    bad_ms: u32,
    good_ms: u32,
    qualified: bool,
}

impl Debounce {
    /// One tick: `bad` this tick, `dt_ms` the period, `qualify_ms` the time to qualify.
    /// Returns whether the fault is qualified now.
    pub fn update(&mut self, bad: bool, dt_ms: u32, qualify_ms: u32) -> bool {
        if bad {
            self.bad_ms = self.bad_ms.saturating_add(dt_ms);
            self.good_ms = 0;
            if self.bad_ms >= qualify_ms {
                self.qualified = true;
            }
        } else {
            self.bad_ms = 0;
            self.good_ms = self.good_ms.saturating_add(dt_ms);
            if self.good_ms >= HEAL_MS {
                self.qualified = false;
            }
        }
        self.qualified
    }

    /// Qualified now.
    pub fn qualified(&self) -> bool {
        self.qualified
    }

    /// Whether the check was bad on its last tick.
    pub fn bad_now(&self) -> bool {
        self.bad_ms > 0
    }
}

/// The signals when a fault first qualified.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreezeFrame {
    /// Controller time since start (ms).
    pub time_ms: u32,
    pub gear: Gear,
    pub target_gear: Gear,
    pub phase: Phase,
    /// Raw readings as received (before substitution).
    pub engine_rpm: f32,
    pub turbine_rpm: f32,
    pub output_rpm: f32,
    pub throttle_pct: f32,
    pub engine_torque_nm: f32,
    pub oil_temp_degc: f32,
    /// Pressure commands of the tick before (bar).
    pub pressure_bar: [f32; 5],
}

/// One fault's record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultRecord {
    pub fault: Fault,
    /// The reaction taken when it qualified.
    pub reaction: Fallback,
    /// Qualified now.
    pub active: bool,
    /// Times it qualified (an intermittent fault heals and comes back).
    pub occurrences: u16,
    /// Controller time of the last qualification (ms).
    pub last_ms: u32,
    pub freeze: FreezeFrame,
}

/// The fault memory.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultMemory {
    records: Vec<FaultRecord, FAULT_MEMORY_LEN>,
    overflowed: u16,
}

impl FaultMemory {
    /// Enters a qualification of `fault`: a new record with its freeze frame, or one more
    /// occurrence of the old. Returns true if this is a new occurrence.
    pub fn qualify(&mut self, fault: Fault, reaction: Fallback, freeze: FreezeFrame) -> bool {
        if let Some(r) = self.records.iter_mut().find(|r| r.fault == fault) {
            if r.active {
                return false;
            }
            r.active = true;
            r.occurrences = r.occurrences.saturating_add(1);
            r.last_ms = freeze.time_ms;
            r.reaction = reaction;
            return true;
        }
        let rec = FaultRecord {
            fault,
            reaction,
            active: true,
            occurrences: 1,
            last_ms: freeze.time_ms,
            freeze,
        };
        if self.records.push(rec).is_err() {
            self.overflowed = self.overflowed.saturating_add(1);
        }
        true
    }

    /// Marks `fault` healed (its record stays, passive).
    pub fn heal(&mut self, fault: Fault) {
        if let Some(r) = self.records.iter_mut().find(|r| r.fault == fault) {
            r.active = false;
        }
    }

    /// Every record, in the order the faults first occurred.
    pub fn records(&self) -> &[FaultRecord] {
        &self.records
    }

    /// Faults that found the memory full.
    pub fn overflowed(&self) -> u16 {
        self.overflowed
    }

    /// Whether `fault` is active.
    pub fn active(&self, fault: Fault) -> bool {
        self.records.iter().any(|r| r.fault == fault && r.active)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    fn frame(t: u32) -> FreezeFrame {
        FreezeFrame {
            time_ms: t,
            gear: Gear::D2,
            target_gear: Gear::D2,
            phase: Phase::Idle,
            engine_rpm: 0.0,
            turbine_rpm: 0.0,
            output_rpm: 0.0,
            throttle_pct: 0.0,
            engine_torque_nm: 0.0,
            oil_temp_degc: 0.0,
            pressure_bar: [0.0; 5],
        }
    }

    #[test]
    fn a_fault_qualifies_after_its_time_and_heals_after_half_a_second_good() {
        let mut d = Debounce::default();
        let q: std::vec::Vec<bool> = (0..30).map(|_| d.update(true, 10, 200)).collect();
        // Bad for 200 ms at 10 ms ticks: qualified on the 20th tick.
        assert_eq!(q.iter().position(|&x| x), Some(19));
        for k in 0..49 {
            assert!(d.update(false, 10, 200), "healed too early at {k}");
        }
        assert!(!d.update(false, 10, 200));
    }

    #[test]
    fn an_intermittent_fault_keeps_its_first_freeze_frame_and_counts_occurrences() {
        let mut m = FaultMemory::default();
        assert!(m.qualify(Fault::OutputSpeed, Fallback::None, frame(100)));
        assert!(!m.qualify(Fault::OutputSpeed, Fallback::None, frame(150)));
        m.heal(Fault::OutputSpeed);
        assert!(m.qualify(Fault::OutputSpeed, Fallback::None, frame(900)));
        let r = m.records()[0];
        assert_eq!((r.occurrences, r.freeze.time_ms, r.last_ms), (2, 100, 900));
    }

    #[test]
    fn every_fault_has_room_in_the_memory() {
        // One record per fault: the memory never overflows, and what it holds is every code.
        assert!(FAULT_MEMORY_LEN >= Fault::ALL.len());
        let mut m = FaultMemory::default();
        for (k, f) in Fault::ALL.into_iter().enumerate() {
            m.qualify(f, Fallback::None, frame(k as u32));
            m.heal(f);
            m.qualify(f, Fallback::None, frame(1000));
        }
        assert_eq!(m.records().len(), Fault::ALL.len());
        assert_eq!(m.overflowed(), 0);
        for (k, r) in m.records().iter().enumerate() {
            assert_eq!((r.occurrences, r.freeze.time_ms), (2, k as u32));
        }
    }
}
