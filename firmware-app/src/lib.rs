//! What the target programs share: SysTick arithmetic, the instruction-count reference and
//! the UART.
#![no_std]

use cortex_m_semihosting::debug;
// The production build links only if no panic path survives (every program links this
// library). With the `defmt` feature the RTT logger brings its own (re-entrancy) panics, so
// that build halts on panic instead.
#[cfg(feature = "defmt")]
use defmt_rtt as _;
#[cfg(not(feature = "defmt"))]
use panic_never as _;

#[cfg(feature = "defmt")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}

/// Ends the program with a failure exit status (QEMU's semihosting exit).
pub fn fail() -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}

/// SysTick counts elapsed between two reads of the down-counter (24 bits).
pub fn elapsed(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & 0x00FF_FFFF
}

/// 1000 `nop`s: a call to this minus a call to [`nops_0`] is SysTick's count per 1000
/// instructions at the running clock and icount shift.
#[inline(never)]
pub fn nops_1000() {
    // SAFETY: nops touch nothing.
    unsafe {
        core::arch::asm!(
            ".rept 1000",
            "nop",
            ".endr",
            options(nomem, nostack, preserves_flags)
        )
    }
}

/// The same call with no instruction at all.
#[inline(never)]
pub fn nops_0() {
    // SAFETY: as above, with no instruction at all.
    unsafe { core::arch::asm!("", options(nomem, nostack, preserves_flags)) }
}

/// UART0 (CMSDK APB UART at 0x4000_4000, QEMU's first serial port), polled.
pub mod uart {
    /// CMSDK APB UART0 of the MPS2 AN386 image.
    const UART0: usize = 0x4000_4000;
    const DATA: usize = UART0;
    const STATE: usize = UART0 + 0x4;
    const CTRL: usize = UART0 + 0x8;
    const BAUDDIV: usize = UART0 + 0x10;
    const STATE_TX_FULL: u32 = 1;
    const STATE_RX_FULL: u32 = 2;

    fn read(reg: usize) -> u32 {
        // SAFETY: a device register of the UART, mapped on this board.
        unsafe { core::ptr::read_volatile(reg as *const u32) }
    }

    fn write(reg: usize, v: u32) {
        // SAFETY: as above.
        unsafe { core::ptr::write_volatile(reg as *mut u32, v) }
    }

    pub fn init() {
        // The smallest divider QEMU's model accepts; the emulation does not pace by baud rate.
        write(BAUDDIV, 16);
        write(CTRL, 0b11);
    }

    pub fn get_byte() -> u8 {
        while read(STATE) & STATE_RX_FULL == 0 {}
        (read(DATA) & 0xFF) as u8
    }

    pub fn put(bytes: &[u8]) {
        for b in bytes {
            while read(STATE) & STATE_TX_FULL != 0 {}
            write(DATA, u32::from(*b));
        }
    }
}
