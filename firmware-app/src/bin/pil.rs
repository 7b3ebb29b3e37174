//! The shift controller on a Cortex-M4F, closed against the host's plant (processor in the
//! loop, QEMU `mps2-an386`).
//!
//! At reset: validate the calibration region at its flash address — the image the host loaded
//! there as a file of its own — falling back to the built-in defaults with the reason. Then,
//! over UART0 (CMSDK APB UART at 0x4000_4000, QEMU's first serial port), in lockstep: the
//! host's START frame gives the task period; the target answers HELLO (where its calibration
//! came from); each TICK frame (one tick's sensor inputs) is answered by an ANSWER frame (the
//! tick's outputs and the SysTick counts its `step` took); END stops. Frames and codec:
//! `firmware::link`. A frame out of sequence or with a bad CRC ends the program (exit status
//! failure): the host sees the link stop and says so.
#![no_std]
#![no_main]

use calibration_map::{CAL_BASE_ADDRESS, CAL_REGION_SIZE};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use firmware::link::{self, Frame, Receiver};
use firmware::replay::{self, RECORD_LEN};
use firmware::Controller;
use firmware_app::fail;
use firmware_app::uart::{get_byte, init as uart_init, put};
use firmware_app::{elapsed, nops_0, nops_1000};

/// Keeps the default region in the image (the linker script places it).
#[used]
static REGION_KEEP: &[u8; CAL_REGION_SIZE] = &firmware::calibration::DEFAULT_REGION;

fn send(f: &Frame) {
    let mut buf = [0u8; link::MAX_PAYLOAD + link::OVERHEAD];
    let n = f.encode(&mut buf);
    put(buf.get(..n).unwrap_or(&[]));
}

/// The next whole frame, or None if the bytes were not one (the run ends).
fn receive(rx: &mut Receiver) -> Option<Frame> {
    loop {
        match rx.push(get_byte()) {
            None => continue,
            Some(Ok(f)) => return Some(f),
            Some(Err(_)) => return None,
        }
    }
}

#[entry]
fn main() -> ! {
    let Some(p) = cortex_m::Peripherals::take() else {
        fail()
    };
    let mut syst = p.SYST;
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00FF_FFFF);
    syst.clear_current();
    syst.enable_counter();
    uart_init();
    let mut rx = Receiver::default();

    let Some(start) = receive(&mut rx) else {
        fail()
    };
    let (period_ms, start_gear) = match (start.kind, start.data()) {
        (link::START, &[a, b, c, d, g]) => (u32::from_le_bytes([a, b, c, d]), g as i8),
        _ => fail(),
    };
    // SAFETY: the calibration region is flash, mapped and readable for its whole size; it is
    // read through its address (not the symbol) because the host flashed its own image there.
    let region: &[u8] =
        unsafe { core::slice::from_raw_parts(CAL_BASE_ADDRESS as *const u8, CAL_REGION_SIZE) };
    let Some(controller) =
        cortex_m::singleton!(: Controller = Controller::from_region(region, period_ms))
    else {
        fail()
    };
    // A run that starts rolling starts with its gear engaged, as the host's controller does.
    if let Some(g) = firmware::Gear::forward(start_gear) {
        controller.assume_engaged(g);
    }
    // Cost of the measurement itself, and SysTick counts per 1000 instructions (a call running
    // 1000 nops minus the same call running none).
    let a = SYST::get_current();
    let b = SYST::get_current();
    let overhead = elapsed(a, b);
    let a = SYST::get_current();
    nops_1000();
    let b = SYST::get_current();
    nops_0();
    let c = SYST::get_current();
    let per_1000 = elapsed(a, b).saturating_sub(elapsed(b, c));
    let mut hello = [0u8; 14];
    for (d, s) in hello.iter_mut().zip(
        link::hello_payload(region, controller.calibration_source())
            .iter()
            .chain(&per_1000.to_le_bytes()),
    ) {
        *d = *s;
    }
    send(&Frame::new(link::HELLO, 0, &hello));
    let mut expect: u32 = 1;
    loop {
        let Some(f) = receive(&mut rx) else { fail() };
        match f.kind {
            link::TICK if f.seq == expect => {
                let Some(Ok(rec)) = f
                    .data()
                    .get(..RECORD_LEN)
                    .map(<&[u8; RECORD_LEN]>::try_from)
                else {
                    fail()
                };
                let inputs = replay::decode(rec);
                let t0 = SYST::get_current();
                let outputs = controller.step(&inputs);
                let t1 = SYST::get_current();
                let cycles = elapsed(t0, t1).saturating_sub(overhead);
                let mut payload = [0u8; link::OUTPUTS_LEN + 4];
                for (d, s) in payload.iter_mut().zip(
                    link::encode_outputs(&outputs)
                        .iter()
                        .chain(&cycles.to_le_bytes()),
                ) {
                    *d = *s;
                }
                send(&Frame::new(link::ANSWER, f.seq, &payload));
                expect = expect.wrapping_add(1);
            }
            link::END => {
                debug::exit(debug::EXIT_SUCCESS);
                loop {}
            }
            _ => fail(),
        }
    }
}
