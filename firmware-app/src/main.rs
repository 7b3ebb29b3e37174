//! The shift controller on a Cortex-M4F (QEMU `mps2-an386`).
//!
//! At reset: validate the calibration region at its flash address (falling back to the
//! built-in defaults with the reason), then replay the recorded drive tick by tick, folding
//! every tick's outputs into a CRC-32, and measure each `step` with SysTick. Results go out over
//! semihosting as `key: value` lines; the exit status is success.
//!
//! No `core::fmt` (numbers are formatted by hand) and `panic-never` as the panic handler: the
//! program links only if no panic path survives optimisation (see below for `defmt`).
#![no_std]
#![no_main]

use core::mem::size_of;

use calibration_map::{CAL_BASE_ADDRESS, CAL_REGION_SIZE};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use firmware::replay::{self, RECORD_LEN};
use firmware::{CalSource, Controller};
use firmware_app::{elapsed, nops_0, nops_1000};
// The panic handler (panic-never, or a halt with `defmt`) is the library's.

/// Task period of the replayed drive (ms).
const PERIOD_MS: u32 = 10;

include!(concat!(env!("OUT_DIR"), "/inputs_len.rs"));
#[link_section = ".replay"]
static INPUTS: [u8; INPUTS_LEN] = *include_bytes!(concat!(env!("OUT_DIR"), "/inputs.bin"));

/// Keeps the default region in the image (the linker script places it).
#[used]
static REGION_KEEP: &[u8; CAL_REGION_SIZE] = &firmware::calibration::DEFAULT_REGION;

struct Out {
    buf: [u8; 96],
    len: usize,
}

impl Out {
    fn new() -> Out {
        Out {
            buf: [0; 96],
            len: 0,
        }
    }
    fn push(&mut self, b: u8) {
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = b;
            self.len = self.len.saturating_add(1);
        }
    }
    fn str(&mut self, s: &str) -> &mut Out {
        for b in s.bytes() {
            self.push(b);
        }
        self
    }
    fn dec(&mut self, mut v: u64) -> &mut Out {
        let mut digits = [0u8; 20];
        let mut n = 0usize;
        loop {
            if let Some(d) = digits.get_mut(n) {
                *d = b'0'.saturating_add((v % 10) as u8);
            }
            n = n.saturating_add(1);
            v /= 10;
            if v == 0 || n >= digits.len() {
                break;
            }
        }
        while n > 0 {
            n = n.saturating_sub(1);
            let d = digits.get(n).copied().unwrap_or(b'?');
            self.push(d);
        }
        self
    }
    fn hex(&mut self, v: u32) -> &mut Out {
        self.str("0x");
        for k in (0..8u32).rev() {
            let nib = ((v >> k.saturating_mul(4)) & 0xF) as u8;
            self.push(if nib < 10 {
                b'0'.saturating_add(nib)
            } else {
                b'a'.saturating_add(nib.saturating_sub(10))
            });
        }
        self
    }
    fn line(&mut self, out: &mut hio::HostStream) {
        self.push(b'\n');
        let n = self.len.min(self.buf.len());
        let _ = out.write_all(self.buf.get(..n).unwrap_or(&[]));
        self.len = 0;
    }
}

#[entry]
fn main() -> ! {
    let Some(mut stdout) = hio::hstdout().ok() else {
        debug::exit(debug::EXIT_FAILURE);
        loop {}
    };
    let Some(p) = cortex_m::Peripherals::take() else {
        debug::exit(debug::EXIT_FAILURE);
        loop {}
    };
    let mut syst = p.SYST;
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00FF_FFFF);
    syst.clear_current();
    syst.enable_counter();

    // SAFETY: the calibration region is flash, mapped and readable for its whole size; it is
    // read through its address (not the symbol) because a reflash may have replaced it.
    let region: &[u8] =
        unsafe { core::slice::from_raw_parts(CAL_BASE_ADDRESS as *const u8, CAL_REGION_SIZE) };
    // The controller's whole state lives in one static, as in a TCU build.
    let Some(controller) =
        cortex_m::singleton!(: Controller = Controller::from_region(region, PERIOD_MS))
    else {
        debug::exit(debug::EXIT_FAILURE);
        loop {}
    };
    let mut o = Out::new();
    o.str("calibration: ")
        .str(match controller.calibration_source() {
            CalSource::Flash => "flash",
            CalSource::Defaults(_) => "defaults (flashed image refused)",
        });
    o.line(&mut stdout);

    // Cost of the measurement itself.
    let a = SYST::get_current();
    let b = SYST::get_current();
    let overhead = elapsed(a, b);
    // SysTick counts per 1000 instructions at this clock and icount shift: a call running
    // 1000 nops minus the same call running none.
    let a = SYST::get_current();
    nops_1000();
    let b = SYST::get_current();
    nops_0();
    let c = SYST::get_current();
    let per_1000 = elapsed(a, b).saturating_sub(elapsed(b, c));

    let mut state = replay::CHECKSUM_INIT;
    let (mut ticks, mut max, mut sum) = (0u64, 0u32, 0u64);
    for rec in INPUTS.chunks_exact(RECORD_LEN) {
        let Ok(rec) = <&[u8; RECORD_LEN]>::try_from(rec) else {
            break;
        };
        let inputs = replay::decode(rec);
        let t0 = SYST::get_current();
        let outputs = controller.step(&inputs);
        let t1 = SYST::get_current();
        let c = elapsed(t0, t1).saturating_sub(overhead);
        max = max.max(c);
        sum = sum.saturating_add(u64::from(c));
        ticks = ticks.saturating_add(1);
        state = replay::fold(state, &outputs);
    }
    o.str("target_checksum: ")
        .hex(replay::finish(state))
        .line(&mut stdout);
    o.str("ticks: ").dec(ticks).line(&mut stdout);
    o.str("systick_per_1000_nops: ")
        .dec(u64::from(per_1000))
        .line(&mut stdout);
    o.str("systick_max_per_tick: ")
        .dec(u64::from(max))
        .line(&mut stdout);
    o.str("systick_sum: ").dec(sum).line(&mut stdout);
    o.str("controller_state_bytes: ")
        .dec(size_of::<Controller>() as u64)
        .line(&mut stdout);
    debug::exit(debug::EXIT_SUCCESS);
    loop {}
}
