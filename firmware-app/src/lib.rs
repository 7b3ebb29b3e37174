//! What the target programs share: SysTick arithmetic and the instruction-count reference.
#![no_std]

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
