/* UART driver for the Nordic nRF51 UART0 (nRF51 Series Reference Manual v3.0, chapter 29),
 * as on the BBC micro:bit (nRF51822). See include/marv_uart.h.
 *
 * Registers (offsets from 0x40002000): tasks STARTRX 0x000, STOPRX 0x004, STARTTX 0x008,
 * STOPTX 0x00C; events RXDRDY 0x108, TXDRDY 0x11C, ERROR 0x124, RXTO 0x144 (write 0 to clear);
 * INTENSET 0x304 / INTENCLR 0x308 (bit 2 RXDRDY, 7 TXDRDY, 9 ERROR, 17 RXTO); ERRORSRC 0x480
 * (bit 0 overrun, 1 parity, 2 framing, 3 break; write one to clear); ENABLE 0x500 (4 = on);
 * PSELRTS/PSELTXD/PSELCTS/PSELRXD 0x508..0x514 (pin number, 0xFFFFFFFF = not connected);
 * RXD 0x518, TXD 0x51C; BAUDRATE 0x524; CONFIG 0x56C (0: no parity, no flow control).
 * One interrupt line for everything: peripheral id 2 -> IRQ 2. The receiver has a 6-byte FIFO;
 * RXDRDY is raised for every byte moved to RXD. The transmitter takes one byte in TXD and
 * raises TXDRDY when it has gone out: the next byte may be written then, not before.
 * micro:bit v1: TXD = P0.24, RXD = P0.25 (wired to the USB interface chip's UART).
 *
 * qemu 7.2 (hw/char/nrf51_uart.c) differs from the part in ways that matter here:
 *  - register writes are ignored while ENABLE is not 4, except ENABLE itself (the silicon
 *    wants PSELxxx, BAUDRATE and CONFIG written while disabled, which is what we do; qemu ignores
 *    those values anyway: no pins, no baud timing);
 *  - a byte written to TXD goes to the back-end at once and TXDRDY is set at once; a write to
 *    TXD while a byte is still pending is dropped silently;
 *  - when the back-end (pty) was full, TXDRDY is set later, from the back-end's watch callback,
 *    WITHOUT updating the interrupt line: the TX interrupt never comes. marv_uart_service()
 *    (called by the main loop after every wake-up, at the latest 1 ms later with SysTick)
 *    notices TXDRDY with bytes waiting and sends the next byte itself.
 */
#include <stddef.h>
#include <stdint.h>

#include "marv_uart.h"
#include "uart_internal.h"

#define UART0_BASE 0x40002000u
#define UREG(off) (*(volatile uint32_t *)(UART0_BASE + (off)))
#define TASKS_STARTRX UREG(0x000u)
#define TASKS_STOPRX UREG(0x004u)
#define TASKS_STARTTX UREG(0x008u)
#define TASKS_STOPTX UREG(0x00Cu)
#define EVENTS_RXDRDY UREG(0x108u)
#define EVENTS_TXDRDY UREG(0x11Cu)
#define EVENTS_ERROR UREG(0x124u)
#define EVENTS_RXTO UREG(0x144u)
#define INTENSET UREG(0x304u)
#define INTENCLR UREG(0x308u)
#define ERRORSRC UREG(0x480u)
#define ENABLE UREG(0x500u)
#define PSELRTS UREG(0x508u)
#define PSELTXD UREG(0x50Cu)
#define PSELCTS UREG(0x510u)
#define PSELRXD UREG(0x514u)
#define RXD UREG(0x518u)
#define TXD UREG(0x51Cu)
#define BAUDRATE UREG(0x524u)
#define CONFIG UREG(0x56Cu)

#define INT_RXDRDY ((uint32_t)1u << 2)
#define INT_TXDRDY ((uint32_t)1u << 7)
#define INT_ERROR ((uint32_t)1u << 9)
#define ENABLE_ON 4u
#define ERRORSRC_OVERRUN 0x1u
#define ERRORSRC_OTHERS 0xEu /* parity, framing, break */
#define PSEL_DISCONNECTED 0xFFFFFFFFu

#define GPIO_BASE 0x50000000u
#define GPIO_OUTSET (*(volatile uint32_t *)(GPIO_BASE + 0x508u))
#define GPIO_PIN_CNF(n) (*(volatile uint32_t *)(GPIO_BASE + 0x700u + 4u * (n)))
#define PIN_CNF_OUTPUT_DISCONNECTED_INPUT 0x3u /* DIR = output, INPUT = disconnect */
#define PIN_CNF_INPUT 0x0u                     /* DIR = input, INPUT = connect, no pull */

#define MICROBIT_TX_PIN 24u
#define MICROBIT_RX_PIN 25u

#define IRQ_UART0 2u
#define UART_IRQ_PRIORITY 0x40u /* above SysTick (0x80) */

/* BAUDRATE register values of the reference manual (not a formula: Nordic rounds them). */
/* cppcheck-suppress misra-c2012-5.7 ; an untagged type: it has no tag name to clash; cppcheck's addon gives anonymous types generated names (Anonymous0, ...) that repeat from file to file */
static const struct {
    uint32_t baud;
    uint32_t reg;
/* cppcheck-suppress misra-c2012-8.9 ; the reference manual's BAUDRATE table stays at file scope beside the register map; only marv_uart_init reads it, at block scope it would be the same static const object */
} BAUD_TABLE[] = {
    {1200u, 0x0004F000u},   {2400u, 0x0009D000u},   {4800u, 0x0013B000u},
    {9600u, 0x00275000u},   {14400u, 0x003B0000u},  {19200u, 0x004EA000u},
    {28800u, 0x0075F000u},  {38400u, 0x009D5000u},  {57600u, 0x00EBF000u},
    {76800u, 0x013A9000u},  {115200u, 0x01D7E000u}, {230400u, 0x03AFB000u},
    {250000u, 0x04000000u}, {460800u, 0x075F7000u}, {921600u, 0x0EBED000u},
    {1000000u, 0x10000000u},
};

static volatile int g_tx_busy; /* a byte is in TXD, TXDRDY will follow */

/* Next byte into TXD, or the transmitter goes idle (interrupt context or masked). */
static void tx_next(void)
{
    uint8_t b;
    if (marv_uart_tx_get(&b) != 0) {
        g_tx_busy = 1;
        TXD = b;
        marv_uart_g.stats.tx_bytes++;
    } else {
        g_tx_busy = 0;
    }
}

int marv_uart_init(uint32_t baud)
{
    size_t i;
    uint32_t reg = 0u;
    for (i = 0u; i < sizeof BAUD_TABLE / sizeof BAUD_TABLE[0]; ++i) {
        if (BAUD_TABLE[i].baud == baud) {
            reg = BAUD_TABLE[i].reg;
        }
    }
    if (reg == 0u) {
        return MARV_UART_E_BAUD;
    }
    marv_uart_nvic_disable(IRQ_UART0);
    INTENCLR = 0xFFFFFFFFu;
    TASKS_STOPTX = 1u;
    TASKS_STOPRX = 1u;
    ENABLE = 0u;
    /* pins: TXD idles high as an output, RXD an input */
    GPIO_OUTSET = (uint32_t)1u << MICROBIT_TX_PIN;
    GPIO_PIN_CNF(MICROBIT_TX_PIN) = PIN_CNF_OUTPUT_DISCONNECTED_INPUT;
    GPIO_PIN_CNF(MICROBIT_RX_PIN) = PIN_CNF_INPUT;
    PSELTXD = MICROBIT_TX_PIN;
    PSELRXD = MICROBIT_RX_PIN;
    PSELRTS = PSEL_DISCONNECTED;
    PSELCTS = PSEL_DISCONNECTED;
    CONFIG = 0u;
    BAUDRATE = reg;
    marv_uart_reset_state();
    g_tx_busy = 0;
    ENABLE = ENABLE_ON;
    EVENTS_RXDRDY = 0u;
    EVENTS_TXDRDY = 0u;
    EVENTS_ERROR = 0u;
    EVENTS_RXTO = 0u;
    ERRORSRC = ERRORSRC_OVERRUN | ERRORSRC_OTHERS;
    INTENSET = INT_RXDRDY | INT_TXDRDY | INT_ERROR;
    TASKS_STARTRX = 1u;
    TASKS_STARTTX = 1u;
    marv_uart_nvic_enable(IRQ_UART0, UART_IRQ_PRIORITY);
    return MARV_UART_OK;
}

void marv_uart_hw_kick(void)
{
    if (!g_tx_busy) {
        tx_next();
    }
}

void marv_uart_hw_service(void)
{
    if (g_tx_busy && EVENTS_TXDRDY != 0u) { /* TXDRDY without its interrupt (qemu) */
        EVENTS_TXDRDY = 0u;
        marv_uart_g.stats.tx_kicks++;
        tx_next();
    }
}

void marv_uart_hw_rx_resume(void)
{
    INTENSET = INT_RXDRDY; /* RXDRDY is still set: the interrupt comes when unmasked */
}

void marv_uart_nrf51_irq(void)
{
    marv_uart_g.stats.irqs++;
    while (EVENTS_RXDRDY != 0u) {
        if (marv_uart_rx_full() != 0) { /* leave it in RXD (RXDRDY stays set) until there is room */
            INTENCLR = INT_RXDRDY;
            marv_uart_rx_hold();
            break;
        }
        EVENTS_RXDRDY = 0u; /* clear first, then read: the next byte raises it again */
        (void)EVENTS_RXDRDY; /* the write has reached the peripheral */
        (void)marv_uart_rx_put((uint8_t)(RXD & 0xFFu));
    }
    if (EVENTS_ERROR != 0u) {
        const uint32_t src = ERRORSRC;
        EVENTS_ERROR = 0u;
        ERRORSRC = src; /* write one to clear */
        if ((src & ERRORSRC_OVERRUN) != 0u) {
            marv_uart_g.stats.rx_overruns++;
        }
        if ((src & ERRORSRC_OTHERS) != 0u) {
            marv_uart_g.stats.rx_errors++;
        }
    }
    if (EVENTS_TXDRDY != 0u) {
        EVENTS_TXDRDY = 0u;
        (void)EVENTS_TXDRDY;
        tx_next();
    }
}
