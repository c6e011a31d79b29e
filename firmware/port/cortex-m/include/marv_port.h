/**
 * @file marv_port.h
 * @brief Board support of the Cortex-M port: time base (a free-running hardware counter; SysTick
 *        only wakes the loop), idle, stack measurement.
 *
 * The time base is a free-running hardware counter of the processor clock, read (never
 * counted in an interrupt, which loses time when ticks fall due faster than they are taken):
 * on MPS2 the FPGA system control block's COUNTER (25 MHz), on the nRF51 TIMER0 (16 MHz,
 * 32 bit). SysTick runs at 1 kHz only to wake the loop. It gives
 *  - marv_port_millis(): milliseconds since marv_port_init() (the controller's clock, wraps
 *    after 49.7 days, which the core handles: every time difference is unsigned);
 *  - marv_port_clock(): counter ticks since marv_port_init() (64 bit). On silicon that is
 *    core clock cycles. Under `qemu-system-arm -icount shift=0` guest time advances
 *    exactly 1 ns per executed instruction, so one tick is MARV_BOARD_CPU_HZ^-1 s = 1e9 /
 *    MARV_BOARD_CPU_HZ instructions (40 on MPS2 at 25 MHz, 62.5 on the nRF51 at 16 MHz):
 *    a deterministic instruction count with that resolution.
 * Every reading is from the main loop (not from an interrupt handler), at least once a
 * control period (the 32-bit counters wrap after 171.8 s / 268.4 s).
 * The application's loop sleeps (WFI) between interrupts; the SysTick interrupt wakes it every
 * millisecond, so it sees its next deadline within 1 ms.
 *
 * Board constants come from CMake (firmware/port/cortex-m/CMakeLists.txt):
 *   MARV_BOARD_CPU_HZ   processor clock in Hz, also the rate of the time base's counter (MPS2
 *                       FPGAIO COUNTER 25 MHz, nRF51 TIMER0 16 MHz) and SysTick's clock
 *   MARV_BOARD_NAME     "mps2-an386" or "microbit"
 */
#ifndef MARV_PORT_H
#define MARV_PORT_H

#include <stdint.h>

#ifndef MARV_BOARD_CPU_HZ
#error "MARV_BOARD_CPU_HZ must be defined by the build"
#endif

/** Start the time base's counter and SysTick at 1 kHz with its interrupt enabled. Call once,
 *  first thing in main(). */
void marv_port_init(void);

/** Milliseconds since marv_port_init(). */
uint32_t marv_port_millis(void);

/** Ticks of the time base's free-running counter (MARV_BOARD_CPU_HZ) since marv_port_init(),
 *  64 bit: the 32-bit counter is read and its advance since the previous reading added (exact
 *  across its wrap, as readings come at least once a wrap period), so a reading is never earlier
 *  than the previous one. */
uint64_t marv_port_clock(void);

/** Microseconds since marv_port_init() (no 64-bit division). */
uint64_t marv_port_micros(void);

/** marv_port_clock() and, in *us (may be NULL), the microseconds of the same reading. */
uint64_t marv_port_clock_us(uint64_t *us);

/** Sleep until the next interrupt (WFI). Also wakes with interrupts masked (PRIMASK), when one
 *  is pending: mask, check for work, idle, unmask, and no interrupt is missed. */
void marv_port_idle(void);

/** Mask / unmask interrupts (PRIMASK). */
void marv_port_irq_disable(void);
void marv_port_irq_enable(void);

/** Busy loop of exactly `n` iterations of a 2-instruction loop (subs + bne), n >= 1; used to
 *  calibrate instructions per clock tick under qemu -icount. */
void marv_port_spin(uint32_t n);

/** Current stack pointer. */
uintptr_t marv_port_sp(void);

/** Fill the unused stack (from the stack limit up to a margin below the caller's frame) with a
 *  pattern; returns the stack pointer of the caller's frame at the call. */
uintptr_t marv_port_stack_paint(void);

/** Lowest address where the pattern was overwritten since the last paint (the deepest stack
 *  use); `ref` - result = bytes used below `ref`. */
uintptr_t marv_port_stack_low_water(void);

/** Bytes of stack reserved by the linker script (region .stack). */
uint32_t marv_port_stack_size(void);

#endif /* MARV_PORT_H */
