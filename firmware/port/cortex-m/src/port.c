/* SysTick time base, idle, calibration loop and stack measurement. See marv_port.h. */
#include "marv_port.h"

#include <stdint.h>

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SCB_SHPR3 (*(volatile uint32_t *)0xE000ED20u)
#define SCB_ICSR (*(volatile uint32_t *)0xE000ED04u)
#define SCB_ICSR_PENDSTSET 0x04000000u /* SysTick exception pending */

#define SYST_CSR_ENABLE 0x1u
#define SYST_CSR_TICKINT 0x2u
#define SYST_CSR_CLKSOURCE 0x4u /* processor clock */

#define TICKS_PER_MS ((uint32_t)(MARV_BOARD_CPU_HZ / 1000u))
#define STACK_PATTERN 0xA5C3A5C3u
#define STACK_MARGIN 64u /* bytes left unpainted below the caller's stack pointer */

extern uint32_t __stack_limit__;
extern uint32_t __stack_top__;

void SysTick_Handler(void);

static volatile uint32_t g_millis;
static volatile uint32_t g_millis_hi; /* wraps of g_millis (every 49.7 days) */

void SysTick_Handler(void)
{
    const uint32_t m = g_millis + 1u;
    if (m == 0u) {
        g_millis_hi = g_millis_hi + 1u;
    }
    g_millis = m;
}

void marv_port_init(void)
{
    g_millis = 0u;
    g_millis_hi = 0u;
    SYST_CSR = 0u;
    SYST_RVR = TICKS_PER_MS - 1u;
    SYST_CVR = 0u;
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | 0x80000000u; /* SysTick: middle priority */
    SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_TICKINT | SYST_CSR_CLKSOURCE;
    __asm__ volatile("cpsie i" ::: "memory");
}

uint32_t marv_port_millis(void)
{
    return g_millis;
}

/* The last reading (main loop only): a wrap of the counter whose interrupt has not been taken
 * yet shows as a count above the last one within the same millisecond. */
static uint32_t g_last_ms, g_last_cvr, g_wrapped_ms;
static uint8_t g_wrapped;
static uint64_t g_last_ms64;
static uint32_t g_last_elapsed;

/* Milliseconds (64 bit) and the SysTick ticks elapsed in the current millisecond, never
 * earlier than the previous reading. */
static void read_time(uint64_t *ms64, uint32_t *elapsed)
{
    uint32_t ms, hi, cvr, pend, el;
    uint64_t m;
    do {
        hi = g_millis_hi;
        ms = g_millis;
        cvr = SYST_CVR;
        pend = SCB_ICSR & SCB_ICSR_PENDSTSET;
    } while (ms != g_millis || hi != g_millis_hi); /* the interrupt ran in between: again */
    m = ((uint64_t)hi << 32) | ms;
    /* The counter runs down from TICKS_PER_MS - 1 to 0 and reloads; the interrupt that counts
     * the millisecond may not have been taken yet. When it is pending (read before the
     * re-check, so an interrupt taken after it repeats the reading) and the count is near the
     * top, the reading belongs to the next millisecond. qemu's timer model can show the
     * reloaded count before it raises the exception: that is seen when an earlier reading of
     * the same millisecond had a lower count; otherwise (the first reading after a long gap)
     * the reading can be up to 1 ms early, and the clamp below keeps the clock monotonic. */
    if (g_wrapped && g_wrapped_ms == ms) {
        m += 1u;
    } else if ((pend != 0u && cvr > TICKS_PER_MS / 2u) ||
               (ms == g_last_ms && cvr > g_last_cvr)) {
        g_wrapped = 1u;
        g_wrapped_ms = ms;
        m += 1u;
    } else {
        g_wrapped = 0u;
        g_last_ms = ms;
        g_last_cvr = cvr;
    }
    el = TICKS_PER_MS - 1u - cvr;
    if (m < g_last_ms64 || (m == g_last_ms64 && el < g_last_elapsed)) {
        m = g_last_ms64; /* never backwards */
        el = g_last_elapsed;
    }
    g_last_ms64 = m;
    g_last_elapsed = el;
    *ms64 = m;
    *elapsed = el;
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
    if (us != 0) {
        *us = ms * 1000u + el / (TICKS_PER_MS / 1000u);
    }
    return ms * TICKS_PER_MS + el;
}

uint64_t marv_port_micros(void)
{
    uint64_t ms;
    uint32_t el;
    read_time(&ms, &el);
    return ms * 1000u + el / (TICKS_PER_MS / 1000u);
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
        *p++ = STACK_PATTERN;
    }
    return sp;
}

uintptr_t marv_port_stack_low_water(void)
{
    const volatile uint32_t *p = &__stack_limit__;
    while (p < &__stack_top__ && *p == STACK_PATTERN) {
        ++p;
    }
    return (uintptr_t)p;
}

uint32_t marv_port_stack_size(void)
{
    return (uint32_t)((uintptr_t)&__stack_top__ - (uintptr_t)&__stack_limit__);
}
