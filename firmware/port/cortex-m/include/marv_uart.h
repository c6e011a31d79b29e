/**
 * @file marv_uart.h
 * @brief UART of the Cortex-M port: interrupt-driven receive and transmit through ring buffers.
 *
 * One UART per image (the board's console/host UART), 8N1, no flow control. A real UART holds
 * one received byte (CMSDK) or a few (nRF51: 6) until software reads it, and the application
 * sleeps in WFI between 10 Hz steps, so both directions run from the UART interrupt:
 *  - receive: the interrupt moves every byte from the data register into a RX ring of
 *    MARV_UART_RX_RING bytes; marv_uart_read() takes bytes out. When the ring is full the
 *    interrupt leaves the byte in the UART and masks the receive interrupt (counted in
 *    rx_holds); the next marv_uart_read() that makes room unmasks it and the byte comes in.
 *    Meanwhile the UART's own buffer (CMSDK: 1 byte, nRF51: 6) fills: on silicon the bytes
 *    after it are lost and counted from the overrun flag (rx_overruns), as any byte the
 *    hardware lost because the interrupt came too late; under qemu the back-end is not read
 *    while that buffer is full, so the bytes wait in the pty and nothing is lost. Software
 *    never drops a byte it was handed (rx_ring_overflows stays 0; kept for the counters'
 *    layout and for drivers that cannot hold).
 *  - transmit: marv_uart_write() copies into a TX ring of MARV_UART_TX_RING bytes and returns
 *    at once (never blocks; it queues what fits and says how much); the first byte is written
 *    to the data register at once if the transmitter is idle, the TX interrupt sends the rest.
 * The rings are single-producer/single-consumer (interrupt on one side, the main loop on the
 * other), so neither side needs to mask interrupts except for the short transmitter kick-off
 * and the resume after a receive hold.
 * Call everything from the main loop (thread mode), not from other interrupt handlers.
 *
 * Drivers (one is linked per board, see firmware/port/cortex-m/CMakeLists.txt):
 *  - src/uart_cmsdk.c: ARM CMSDK APB UART, UART0 of the MPS2 boards (mps2-an385/-an386):
 *    base 0x40004000, IRQ 0 = UART0 RX, IRQ 1 = UART0 TX, IRQ 12 = overrun of UARTs 0-2
 *    combined; BAUDDIV = 25 MHz / baud (>= 16).
 *  - src/uart_nrf51.c: nRF51 UART0 (micro:bit): base 0x40002000, IRQ 2; TXD on P0.24, RXD on
 *    P0.25 (the micro:bit's USB interface chip); BAUDRATE from Nordic's table (1200..1M).
 *
 * qemu (7.2) models neither baud timing nor line errors: a byte written to the data register
 * is handed to the character back-end (here a pty) at once, and a received byte is offered to
 * the guest as soon as the holding register/FIFO has room (the back-end is not read while it
 * is full, so under qemu nothing is ever lost on receive, unlike on silicon, where a byte
 * arrives every 10 bit times whether or not software is ready). BAUDDIV/BAUDRATE are checked
 * and programmed as for the real part. See docs/microcontroller.md, "UART and SLCAN".
 *
 * Error codes (-820..-839, the port's UART range; the CAN HAL has -800..-819).
 */
#ifndef MARV_UART_H
#define MARV_UART_H

#include <stddef.h>
#include <stdint.h>

#define MARV_UART_OK 0
#define MARV_UART_E_BAUD (-821) /**< baud rate not supported by this UART / clock */

/** Ring sizes (powers of two). */
#ifndef MARV_UART_RX_RING
#define MARV_UART_RX_RING 256u
#endif
#ifndef MARV_UART_TX_RING
#define MARV_UART_TX_RING 256u
#endif

typedef struct {
    uint32_t rx_bytes;          /**< bytes put into the RX ring */
    uint32_t tx_bytes;          /**< bytes written to the transmit data register */
    uint32_t rx_overruns;       /**< hardware overrun flags seen (bytes lost in the UART) */
    uint32_t rx_ring_overflows; /**< bytes dropped because the RX ring was full */
    uint32_t rx_errors;         /**< framing/parity/break errors reported (nRF51 ERRORSRC) */
    uint32_t tx_refused;        /**< bytes marv_uart_write() could not queue (TX ring full) */
    uint32_t irqs;              /**< UART interrupt handler entries */
    uint32_t tx_kicks;          /**< transmissions (re)started outside the TX interrupt */
    uint32_t rx_holds;          /**< times reception paused on a full RX ring */
} marv_uart_stats;

/**
 * Configure the UART for `baud` 8N1, empty both rings, clear the counters, enable receive and
 * transmit, their interrupts, and the interrupt line(s) in the NVIC. Interrupts must be enabled
 * globally (marv_port_init() does "cpsie i"). Can be called again to change the rate.
 * @return MARV_UART_OK or MARV_UART_E_BAUD (CMSDK: 25 MHz / baud not in 16..2^20 or more than
 *         2 % off; nRF51: not one of 1200, 2400, 4800, 9600, 14400, 19200, 28800, 38400,
 *         57600, 76800, 115200, 230400, 250000, 460800, 921600, 1000000). The UART is left
 *         untouched on error.
 */
int marv_uart_init(uint32_t baud);

/** Queue up to n bytes for sending (non-blocking). @return the number queued (0..n). */
size_t marv_uart_write(const uint8_t *data, size_t n);

/** Take up to max received bytes out of the RX ring (non-blocking). @return the number. */
size_t marv_uart_read(uint8_t *buf, size_t max);

/** Bytes waiting in the RX ring. */
size_t marv_uart_rx_available(void);

/** Free space in the TX ring (what a marv_uart_write() would take now, at least). */
size_t marv_uart_tx_free(void);

/** Bytes not yet handed to the transmit data register (0: everything went out). */
size_t marv_uart_tx_pending(void);

/**
 * Main-loop housekeeping, once per wake-up: restarts the transmitter if bytes wait in the TX
 * ring while no transmit interrupt is coming. On silicon that never happens; qemu's nRF51 model
 * sets TXDRDY without raising the interrupt when the byte had to wait for the back-end (the pty
 * was full), so there the next byte would never be sent (qemu hw/char/nrf51_uart.c,
 * uart_transmit()). Cheap: a register read and a compare.
 */
void marv_uart_service(void);

/** Copy of the counters. */
void marv_uart_get_stats(marv_uart_stats *out);

/* Interrupt handlers (placed in the vector table by src/startup.c, per board). */
void marv_uart_cmsdk_rx_irq(void);  /**< MPS2 IRQ 0 */
void marv_uart_cmsdk_tx_irq(void);  /**< MPS2 IRQ 1 */
void marv_uart_cmsdk_ovf_irq(void); /**< MPS2 IRQ 12 */
void marv_uart_nrf51_irq(void);     /**< nRF51 IRQ 2 */

#endif /* MARV_UART_H */
