/* UART driver for the ARM CMSDK APB UART (Cortex-M System Design Kit, ARM DDI0479), UART0 of the
 * MPS2 FPGA boards (AN385 Cortex-M3, AN386 Cortex-M4). See include/marv_uart.h.
 *
 * Registers (offsets from 0x40004000): DATA 0x00 (read: received byte, clears RXFULL; write:
 * byte to send), STATE 0x04 (bit 0 TX buffer full, 1 RX buffer full, 2 TX overrun, 3 RX overrun;
 * the overrun bits are write-one-to-clear), CTRL 0x08 (0 TX enable, 1 RX enable, 2 TX interrupt,
 * 3 RX interrupt, 4 TX overrun interrupt, 5 RX overrun interrupt), INTSTATUS/INTCLEAR 0x0C
 * (same bit order TX, RX, TXO, RXO; write one to clear), BAUDDIV 0x10 (PCLK / baud, >= 16).
 * Interrupt lines on MPS2 AN385/AN386: UART0 RX = IRQ 0, UART0 TX = IRQ 1, the overrun lines of
 * UARTs 0..2 ORed into IRQ 12 (qemu hw/arm/mps2.c; the AN385 application note).
 *
 * The TX interrupt is raised when the TX buffer goes from full to empty, not while it is empty,
 * so an idle transmitter must be started by writing the first byte from thread mode
 * (marv_uart_hw_kick); the interrupt then keeps it going. The RX interrupt flag is cleared
 * before the data register is read: a byte that lands in between raises it again instead of
 * being stranded (RXFULL set, no interrupt pending).
 *
 * qemu 7.2 (hw/char/cmsdk-apb-uart.c): BAUDDIV only goes to the back-end's serial parameters
 * (a pty ignores them); a written byte goes to the back-end at once and TXFULL clears at once
 * (unless the back-end is full: then it clears when the back-end takes it), so the TX interrupt
 * follows the write immediately; a byte is received only while RXFULL is clear.
 */
#include <stdint.h>

#include "marv_uart.h"
#include "uart_internal.h"

#ifndef MARV_BOARD_CPU_HZ
#error "MARV_BOARD_CPU_HZ (the APB clock of the UART on MPS2) must be defined by the build"
#endif

#define UART0_BASE 0x40004000u
#define UART_DATA (*(volatile uint32_t *)(UART0_BASE + 0x00u))
#define UART_STATE (*(volatile uint32_t *)(UART0_BASE + 0x04u))
#define UART_CTRL (*(volatile uint32_t *)(UART0_BASE + 0x08u))
#define UART_INT (*(volatile uint32_t *)(UART0_BASE + 0x0Cu))
#define UART_BAUDDIV (*(volatile uint32_t *)(UART0_BASE + 0x10u))

#define STATE_TXFULL 0x1u
#define STATE_RXFULL 0x2u
#define STATE_TXOVR 0x4u
#define STATE_RXOVR 0x8u
#define CTRL_TXEN 0x01u
#define CTRL_RXEN 0x02u
#define CTRL_TXIE 0x04u
#define CTRL_RXIE 0x08u
#define CTRL_RXOIE 0x20u
#define INT_TX 0x1u
#define INT_RX 0x2u
#define INT_TXO 0x4u
#define INT_RXO 0x8u

#define IRQ_UART0_RX 0u
#define IRQ_UART0_TX 1u
#define IRQ_UART_OVF 12u
#define UART_IRQ_PRIORITY 0x40u /* above SysTick (0x80, the 1 ms wake-up) */

#define PCLK_HZ ((uint32_t)(MARV_BOARD_CPU_HZ))
#define BAUDDIV_MIN 16u
#define BAUDDIV_MAX 0xFFFFFu /* 20-bit field */

/* Send while the buffer takes bytes (with interrupts masked or from the TX interrupt). */
static void tx_pump(void)
{
    uint8_t b;
    while ((UART_STATE & STATE_TXFULL) == 0u && (marv_uart_tx_get(&b) != 0)) {
        UART_DATA = b;
        marv_uart_g.stats.tx_bytes++;
    }
}

static void count_overruns(void)
{
    const uint32_t st = UART_STATE;
    if ((st & STATE_RXOVR) != 0u) {
        marv_uart_g.stats.rx_overruns++;
    }
    if ((st & (STATE_RXOVR | STATE_TXOVR)) != 0u) {
        UART_STATE = st & (STATE_RXOVR | STATE_TXOVR); /* write one to clear */
    }
}

int marv_uart_init(uint32_t baud)
{
    uint32_t div;
    uint32_t actual;
    uint32_t diff;
    if (baud == 0u || baud > PCLK_HZ / BAUDDIV_MIN) {
        return MARV_UART_E_BAUD;
    }
    div = (PCLK_HZ + baud / 2u) / baud;
    if (div < BAUDDIV_MIN || div > BAUDDIV_MAX) {
        return MARV_UART_E_BAUD;
    }
    actual = PCLK_HZ / div;
    diff = actual > baud ? actual - baud : baud - actual;
    if (diff > baud / 50u) { /* more than 2 % off: the far end would see framing errors */
        return MARV_UART_E_BAUD;
    }
    marv_uart_nvic_disable(IRQ_UART0_RX);
    marv_uart_nvic_disable(IRQ_UART0_TX);
    marv_uart_nvic_disable(IRQ_UART_OVF);
    UART_CTRL = 0u;
    UART_STATE = STATE_RXOVR | STATE_TXOVR;
    UART_INT = INT_TX | INT_RX | INT_TXO | INT_RXO;
    while ((UART_STATE & STATE_RXFULL) != 0u) {
        (void)UART_DATA; /* a stale byte from before */
    }
    marv_uart_reset_state();
    UART_BAUDDIV = div;
    UART_CTRL = CTRL_TXEN | CTRL_RXEN | CTRL_TXIE | CTRL_RXIE | CTRL_RXOIE;
    marv_uart_nvic_enable(IRQ_UART0_RX, UART_IRQ_PRIORITY);
    marv_uart_nvic_enable(IRQ_UART0_TX, UART_IRQ_PRIORITY);
    marv_uart_nvic_enable(IRQ_UART_OVF, UART_IRQ_PRIORITY);
    return MARV_UART_OK;
}

void marv_uart_hw_kick(void)
{
    tx_pump(); /* an idle transmitter: no TX interrupt will come by itself */
}

void marv_uart_hw_service(void)
{
    if ((UART_STATE & STATE_TXFULL) == 0u && marv_uart_tx_pending() > 0u) {
        marv_uart_g.stats.tx_kicks++;
        tx_pump();
    }
}

void marv_uart_cmsdk_rx_irq(void)
{
    marv_uart_g.stats.irqs++;
    UART_INT = INT_RX; /* first: a byte arriving after the last read raises it again */
    while ((UART_STATE & STATE_RXFULL) != 0u) {
        if (marv_uart_rx_full() != 0) { /* leave it in DATA until there is room */
            UART_CTRL &= ~CTRL_RXIE;
            marv_uart_rx_hold();
            break;
        }
        (void)marv_uart_rx_put((uint8_t)(UART_DATA & 0xFFu));
    }
    count_overruns();
}

void marv_uart_hw_rx_resume(void)
{
    /* The RX interrupt status is only raised for a byte that arrives while RXIE is set, so:
     * enable first, then take the byte that waited (a byte arriving after that interrupts) */
    UART_CTRL |= CTRL_RXIE;
    while ((UART_STATE & STATE_RXFULL) != 0u && (marv_uart_rx_full() == 0)) {
        (void)marv_uart_rx_put((uint8_t)(UART_DATA & 0xFFu));
    }
    if ((UART_STATE & STATE_RXFULL) != 0u && (marv_uart_rx_full() != 0)) { /* full again at once */
        UART_CTRL &= ~CTRL_RXIE;
        marv_uart_rx_hold();
    }
}

void marv_uart_cmsdk_tx_irq(void)
{
    marv_uart_g.stats.irqs++;
    UART_INT = INT_TX;
    tx_pump();
}

void marv_uart_cmsdk_ovf_irq(void)
{
    marv_uart_g.stats.irqs++;
    count_overruns();
    UART_INT = INT_RXO | INT_TXO;
}
