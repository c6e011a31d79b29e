/* SysTick time base, idle, calibration loop and stack measurement. See marv_port.h. */
#include "marv_port.h"

#include <stdint.h>

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SCB_SHPR3 (*(volatile uint32_t *)0xE000ED20u)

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

void SysTick_Handler(void)
{
    g_millis = g_millis + 1u;
}

void marv_port_init(void)
{
    g_millis = 0u;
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

uint64_t marv_port_clock(void)
{
    uint32_t ms, cvr;
    do {
        ms = g_millis;
        cvr = SYST_CVR;
    } while (ms != g_millis); /* a reload (and its interrupt) in between: read again */
    /* The counter runs down from TICKS_PER_MS - 1 to 0; elapsed in this ms = RVR - CVR. */
    return (uint64_t)ms * TICKS_PER_MS + (uint64_t)(TICKS_PER_MS - 1u - cvr);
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
