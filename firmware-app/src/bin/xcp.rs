//! The XCP slave on the Cortex-M4F: XCP on SxI over UART0 (QEMU `mps2-an386`'s first serial
//! port), header LEN_CTR_WORD — a 16-bit length and counter, as XCP on Ethernet's — and no
//! checksum. The calibration region at its flash address is offered as on the host
//! (`firmware::xcp_pages`): the reference page read-only, the working page in RAM, writes
//! checked per parameter. Built with `panic-never`: the slave has no panic path.
#![no_std]
#![no_main]

use calibration_map::{CAL_BASE_ADDRESS, CAL_REGION_SIZE};
use cortex_m_rt::entry;
use firmware::xcp_pages::CalibrationPages;
use firmware_app::{fail, uart};
use xcp::slave::MAX_CTO;
use xcp::{eth, Slave};

/// Keeps the default region in the image (the linker script places it).
#[used]
static REGION_KEEP: &[u8; CAL_REGION_SIZE] = &firmware::calibration::DEFAULT_REGION;

#[entry]
fn main() -> ! {
    uart::init();
    // SAFETY: the calibration region is flash, mapped and readable for its whole size.
    let region: &[u8] =
        unsafe { core::slice::from_raw_parts(CAL_BASE_ADDRESS as *const u8, CAL_REGION_SIZE) };
    let (cal, _source) = firmware::calibration::select(region);
    let Some(pages) = cortex_m::singleton!(: CalibrationPages = CalibrationPages::new(&cal)) else {
        fail()
    };
    let Some(slave) = cortex_m::singleton!(: Slave = Slave::new(&[])) else {
        fail()
    };
    let mut ctr: u16 = 0;
    let mut cmd = [0u8; MAX_CTO];
    let mut res = [0u8; MAX_CTO];
    let mut out = [0u8; MAX_CTO + eth::HEADER_LEN];
    loop {
        let head = [
            uart::get_byte(),
            uart::get_byte(),
            uart::get_byte(),
            uart::get_byte(),
        ];
        let len = usize::from(u16::from_le_bytes([head[0], head[1]]));
        if len == 0 || len > MAX_CTO {
            // No packet of ours: drop the header, wait for the next.
            continue;
        }
        for b in cmd.iter_mut().take(len) {
            *b = uart::get_byte();
        }
        let n = slave.command(pages, cmd.get(..len).unwrap_or(&[]), &mut res);
        if n > 0 {
            let k = eth::encode(ctr, res.get(..n).unwrap_or(&[]), &mut out);
            ctr = ctr.wrapping_add(1);
            uart::put(out.get(..k).unwrap_or(&[]));
        }
    }
}
