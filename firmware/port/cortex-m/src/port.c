/* Time base (a free-running counter read, SysTick for the 1 ms wake-up), idle, calibration
 * loop and stack measurement. See marv_port.h. */
#include "marv_port.h"

#include <stddef.h>
#include <stdint.h>

#include "ld_symbols.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SCB_SHPR3 (*(volatile uint32_t *)0xE000ED20u)

#define SYST_CSR_ENABLE 0x1u
#define SYST_CSR_TICKINT 0x2u
#define SYST_CSR_CLKSOURCE 0x4u /* processor clock */

#define TICKS_PER_MS ((uint32_t)MARV_BOARD_CPU_HZ / 1000u)
#define TICKS_PER_US (TICKS_PER_MS / 1000u)
#define STACK_PATTERN 0xA5C3A5C3u
#define STACK_MARGIN 64u /* bytes left unpainted below the caller's stack pointer */

void SysTick_Handler(void);

void SysTick_Handler(void)
{
    /* Only wakes the loop from WFI every millisecond: the time is read from the board's
     * free-running counter (read_time), never counted here. */
}

static void time_init(void);

void marv_port_init(void)
{
    SYST_CSR = 0u;
    SYST_RVR = TICKS_PER_MS - 1u;
    SYST_CVR = 0u;
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | 0x80000000u; /* SysTick: middle priority */
    time_init();
    SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_TICKINT | SYST_CSR_CLKSOURCE;
    __asm__ volatile("cpsie i" ::: "memory");
}

/* The time comes from a free-running hardware counter of the processor clock, read rather than
 * counted: MPS2 (AN385/AN386) the FPGA system control block's COUNTER (25 MHz reference clock,
 * PRESCALE 0: one count a clock), nRF51 TIMER0 in 32-bit timer mode at 16 MHz (PRESCALER 0),
 * read through its CAPTURE task. Counting SysTick interrupts instead loses time: a tick taken
 * late is still counted once, but two that fall due while the core cannot take them (a long
 * critical section, or qemu's timer thread starved by a loaded host) are taken as one. Under
 * qemu on a loaded host that made the firmware's clock 10-15 % slow (257 control steps in 30 s
 * of real time, test_pil). SysTick still wakes the loop every millisecond. The 32-bit counters
 * wrap every 171.8 s (MPS2) / 268.4 s (nRF51): the clock is read at least every control period,
 * far more often, and the difference of two readings is exact across a wrap. */
#if defined(MARV_BOARD_MPS2)
#define FPGAIO_COUNTER (*(volatile uint32_t *)0x40028018u)
#define FPGAIO_PRESCALE (*(volatile uint32_t *)0x4002801Cu)

static void counter_start(void)
{
    FPGAIO_PRESCALE = 0u;
}

static uint32_t counter_read(void)
{
    return FPGAIO_COUNTER;
}
#elif defined(MARV_BOARD_NRF51)
#define TIMER0_TASKS_START (*(volatile uint32_t *)0x40008000u)
#define TIMER0_TASKS_CLEAR (*(volatile uint32_t *)0x4000800Cu)
#define TIMER0_TASKS_CAPTURE0 (*(volatile uint32_t *)0x40008040u)
#define TIMER0_MODE (*(volatile uint32_t *)0x40008504u)
#define TIMER0_BITMODE (*(volatile uint32_t *)0x40008508u)
#define TIMER0_PRESCALER (*(volatile uint32_t *)0x40008510u)
#define TIMER0_CC0 (*(volatile uint32_t *)0x40008540u)

static void counter_start(void)
{
    TIMER0_MODE = 0u;      /* timer */
    TIMER0_BITMODE = 3u;   /* 32 bit */
    TIMER0_PRESCALER = 0u; /* 16 MHz */
    TIMER0_TASKS_CLEAR = 1u;
    TIMER0_TASKS_START = 1u;
}

static uint32_t counter_read(void)
{
    TIMER0_TASKS_CAPTURE0 = 1u;
    return TIMER0_CC0;
}
#else
#error "port.c: no free-running counter for this board (MARV_BOARD_MPS2 or MARV_BOARD_NRF51)"
#endif

static uint32_t g_cnt_last; /* the counter at the last reading */
static uint64_t g_cnt_ms;   /* whole milliseconds since marv_port_init() */
static uint32_t g_cnt_el;   /* ticks past g_cnt_ms, < TICKS_PER_MS */

static void time_init(void)
{
    counter_start();
    g_cnt_last = counter_read();
    g_cnt_ms = 0u;
    g_cnt_el = 0u;
}

/* Milliseconds (64 bit) and the ticks elapsed in the current millisecond (main loop only). */
static void read_time(uint64_t *ms64, uint32_t *elapsed)
{
    const uint32_t raw = counter_read();
    uint32_t el = g_cnt_el + (raw - g_cnt_last); /* unsigned: exact across the counter's wrap */
    g_cnt_last = raw;
    if (el >= TICKS_PER_MS) {
        const uint32_t whole = el / TICKS_PER_MS;
        g_cnt_ms += whole;
        el -= whole * TICKS_PER_MS;
    }
    g_cnt_el = el;
    *ms64 = g_cnt_ms;
    *elapsed = el;
}

uint32_t marv_port_millis(void)
{
    uint64_t ms;
    uint32_t el;
    read_time(&ms, &el);
    return (uint32_t)ms;
}

uint64_t marv_port_clock(void)
{
    uint64_t ms;
    uint32_t el;
    read_time(&ms, &el);
    return ms * TICKS_PER_MS + el;
}

uint64_t marv_port_clock_us(uint64_t *us)
{
    uint64_t ms;
    uint32_t el;
    read_time(&ms, &el);
    if (us != NULL) {
        const uint32_t us_in_ms = el / TICKS_PER_US; /* < 1000 */
        *us = ms * 1000u + us_in_ms;
    }
    return ms * TICKS_PER_MS + el;
}

uint64_t marv_port_micros(void)
{
    uint64_t ms;
    uint32_t el;
    uint32_t us_in_ms;
    read_time(&ms, &el);
    us_in_ms = el / TICKS_PER_US; /* < 1000 */
    return ms * 1000u + us_in_ms;
}

void marv_port_irq_disable(void)
{
    __asm__ volatile("cpsid i" ::: "memory");
}

void marv_port_irq_enable(void)
{
    __asm__ volatile("cpsie i" ::: "memory");
}

void marv_port_idle(void)
{
    __asm__ volatile("wfi" ::: "memory");
}

/* cppcheck-suppress misra-c2012-2.7 ; n is the asm statement's input/output operand (the loop counter in a low register); cppcheck does not read asm operands */
void marv_port_spin(uint32_t n)
{
    /* exactly 2 instructions per iteration (GCC hands armv6-m inline assembly to the
     * assembler in divided syntax, where the flag-setting Thumb-1 form is spelt `sub`) */
#if defined(__ARM_ARCH_6M__)
    __asm__ volatile("1:\n\t"
                     "sub %0, #1\n\t"
                     "bne 1b"
                     : "+l"(n)
                     :
                     : "cc");
#else
    __asm__ volatile("1:\n\t"
                     "subs %0, %0, #1\n\t"
                     "bne 1b"
                     : "+l"(n)
                     :
                     : "cc");
#endif
}

uintptr_t marv_port_sp(void)
{
    uintptr_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

uintptr_t marv_port_stack_paint(void)
{
    volatile uint32_t *p = &__stack_limit__;
    const uintptr_t sp = marv_port_sp();
    while ((uintptr_t)p + STACK_MARGIN < sp) {
        *p = STACK_PATTERN;
        p++;
    }
    return sp;
}

uintptr_t marv_port_stack_low_water(void)
{
    const volatile uint32_t *p = &__stack_limit__;
    /* cppcheck-suppress comparePointers ; p walks the stack region from __stack_limit__ up to __stack_top__, both linker symbols bounding the one .stack region (firmware/port/cortex-m/ld/sections.ld) */
    while (p < &__stack_top__ && *p == STACK_PATTERN) {
        ++p;
    }
    return (uintptr_t)p;
}

uint32_t marv_port_stack_size(void)
{
    return (uint32_t)((uintptr_t)&__stack_top__ - (uintptr_t)&__stack_limit__);
}
