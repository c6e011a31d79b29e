/* Vector table and reset handler of the Cortex-M port (no vendor start-up code, no libc crt0).
 *
 * Reset: copy .data from its load address in flash to RAM, zero .bss, enable the FPU on cores
 * that have one (CPACR CP10/CP11 full access, before any floating-point instruction), call
 * main() and hand its return value to semihosting SYS_EXIT_EXTENDED (the qemu exit status).
 * Nothing here touches the FPU, so this file is safe to run before the FPU is on.
 *
 * External interrupts: the board's UART lines go to the UART HAL's handlers (marv_uart.h):
 * MPS2 (MARV_BOARD_MPS2) IRQ 0 UART0 RX, IRQ 1 UART0 TX, IRQ 12 UART overrun; nRF51
 * (MARV_BOARD_NRF51) IRQ 2 UART0. Those handlers are weak aliases of Default_Handler here, so an
 * image without a UART driver (marv_replay) has exactly the old table: every external
 * interrupt ends the run. All other slots stay Default_Handler.
 */
#include <stdint.h>

#include "ld_symbols.h" /* the linker-script symbols (ld/sections.ld) */
#include "marv_semihost.h"
#include "marv_uart.h"

int main(void);
void Reset_Handler(void);
void NMI_Handler(void);
void HardFault_Handler(void);
void Default_Handler(void);
void SysTick_Handler(void); /* src/port.c */

#define MARV_CPACR (*(volatile uint32_t *)0xE000ED88u)

void Reset_Handler(void)
{
    const volatile uint32_t *src = &__data_load__;
    volatile uint32_t *dst = &__data_start__;
    /* volatile: keeps the compiler from turning the loops into memcpy/memset calls, which
     * would run before .data/.bss exist (harmless for newlib's, but not guaranteed). */
    /* cppcheck-suppress comparePointers ; dst walks .data from __data_start__ up to __data_end__, both linker symbols bounding the one .data region (firmware/port/cortex-m/ld/sections.ld) */
    while (dst < &__data_end__) {
        *dst = *src;
        dst++;
        src++;
    }
    dst = &__bss_start__;
    /* cppcheck-suppress comparePointers ; dst walks .bss from __bss_start__ up to __bss_end__, both linker symbols bounding the one .bss region (firmware/port/cortex-m/ld/sections.ld) */
    while (dst < &__bss_end__) {
        *dst = 0u;
        dst++;
    }
#if defined(__ARM_FP)
    MARV_CPACR |= (0xFu << 20); /* CP10, CP11: full access */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    marv_sh_exit(main());
}

static void fault_exit(const char *what)
{
    marv_sh_write(what);
    marv_sh_exit(10); /* MARV_REPLAY_EXIT_FAULT */
}

void NMI_Handler(void) { fault_exit("NMI\n"); }
void HardFault_Handler(void) { fault_exit("HardFault\n"); }
void Default_Handler(void) { fault_exit("unexpected exception\n"); }

/* Overridden by src/uart_cmsdk.c / src/uart_nrf51.c when the image links a UART driver. */
void marv_uart_cmsdk_rx_irq(void) __attribute__((weak, alias("Default_Handler")));
void marv_uart_cmsdk_tx_irq(void) __attribute__((weak, alias("Default_Handler")));
void marv_uart_cmsdk_ovf_irq(void) __attribute__((weak, alias("Default_Handler")));
void marv_uart_nrf51_irq(void) __attribute__((weak, alias("Default_Handler")));

#if defined(MARV_BOARD_MPS2)
#define IRQ0_HANDLER marv_uart_cmsdk_rx_irq
#define IRQ1_HANDLER marv_uart_cmsdk_tx_irq
#define IRQ12_HANDLER marv_uart_cmsdk_ovf_irq
#elif defined(MARV_BOARD_NRF51)
#define IRQ2_HANDLER marv_uart_nrf51_irq
#else
#error "define MARV_BOARD_MPS2 or MARV_BOARD_NRF51 (firmware/port/cortex-m/CMakeLists.txt)"
#endif
#ifndef IRQ0_HANDLER
#define IRQ0_HANDLER Default_Handler
#endif
#ifndef IRQ1_HANDLER
#define IRQ1_HANDLER Default_Handler
#endif
#ifndef IRQ2_HANDLER
#define IRQ2_HANDLER Default_Handler
#endif
#ifndef IRQ12_HANDLER
#define IRQ12_HANDLER Default_Handler
#endif

/* One entry: the initial stack pointer (entry 0) or a handler. */
/* cppcheck-suppress misra-c2012-19.2 ; the Armv6-M/v7-M vector table holds a data address (initial SP, entry 0) and code addresses (handlers): the union stores each as its own type, with no function-to-object pointer conversion (11.1) */
typedef union {
    void (*handler)(void);
    const void *sp;
} marv_vector;

/* declared for rule 8.4; nothing else refers to it by name (the linker script places it) */
/* cppcheck-suppress misra-c2012-19.2 ; the vector table, of the union type marv_vector (reason above) */
extern const marv_vector marv_vectors[48];

/* 16 system entries + 32 external interrupts (only the board's UART lines have handlers; a
 * stray interrupt on another line ends the run). */
/* cppcheck-suppress misra-c2012-19.2 ; the vector table, of the union type marv_vector (reason above) */
__attribute__((section(".isr_vector"), used)) const marv_vector marv_vectors[48] = {
    {.sp = &__stack_top__},
    {.handler = Reset_Handler},
    {.handler = NMI_Handler},
    {.handler = HardFault_Handler},
    {.handler = Default_Handler}, /* MemManage (v7-M) */
    {.handler = Default_Handler}, /* BusFault (v7-M) */
    {.handler = Default_Handler}, /* UsageFault (v7-M) */
    {.handler = 0},
    {.handler = 0},
    {.handler = 0},
    {.handler = 0},
    {.handler = Default_Handler}, /* SVCall */
    {.handler = Default_Handler}, /* DebugMonitor (v7-M) */
    {.handler = 0},
    {.handler = Default_Handler}, /* PendSV */
    {.handler = SysTick_Handler},
    {.handler = IRQ0_HANDLER},    {.handler = IRQ1_HANDLER},    {.handler = IRQ2_HANDLER},
    {.handler = Default_Handler}, {.handler = Default_Handler}, {.handler = Default_Handler},
    {.handler = Default_Handler}, {.handler = Default_Handler}, {.handler = Default_Handler},
    {.handler = Default_Handler}, {.handler = Default_Handler}, {.handler = Default_Handler},
    {.handler = IRQ12_HANDLER},   {.handler = Default_Handler}, {.handler = Default_Handler},
    {.handler = Default_Handler}, {.handler = Default_Handler}, {.handler = Default_Handler},
    {.handler = Default_Handler}, {.handler = Default_Handler}, {.handler = Default_Handler},
    {.handler = Default_Handler}, {.handler = Default_Handler}, {.handler = Default_Handler},
    {.handler = Default_Handler}, {.handler = Default_Handler}, {.handler = Default_Handler},
    {.handler = Default_Handler}, {.handler = Default_Handler}, {.handler = Default_Handler},
    {.handler = Default_Handler}, {.handler = Default_Handler},
};
