/* Private interface between the board-independent half of the UART HAL (src/uart_common.c:
 * rings, counters, read/write) and the one driver linked per board (uart_cmsdk.c or
 * uart_nrf51.c). See include/marv_uart.h. */
#ifndef MARV_UART_INTERNAL_H
#define MARV_UART_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "marv_uart.h"

#if (MARV_UART_RX_RING & (MARV_UART_RX_RING - 1u)) != 0u || MARV_UART_RX_RING < 2u
#error "MARV_UART_RX_RING must be a power of two"
#endif
#if (MARV_UART_TX_RING & (MARV_UART_TX_RING - 1u)) != 0u || MARV_UART_TX_RING < 2u
#error "MARV_UART_TX_RING must be a power of two"
#endif

/* Free-running indices (the difference is the fill level, unsigned wrap-around is intended).
 * RX: the interrupt advances head, the main loop tail. TX: the main loop advances head, the
 * interrupt (or the kick-off with interrupts masked) tail. */
typedef struct {
    volatile uint32_t rx_head;
    volatile uint32_t rx_tail;
    volatile uint32_t tx_head;
    volatile uint32_t tx_tail;
    volatile uint32_t rx_held; /* 1: the driver masked its receive interrupt, ring full */
    uint8_t rx[MARV_UART_RX_RING];
    uint8_t tx[MARV_UART_TX_RING];
    volatile marv_uart_stats stats;
} marv_uart_state;

extern marv_uart_state marv_uart_g;

/* Compiler barrier: ring contents are written before the index that publishes them. */
#define MARV_UART_BARRIER() __asm__ volatile("" ::: "memory")

/* Mask interrupts (PRIMASK), returning the previous state for marv_uart_irq_restore. */
static inline uint32_t marv_uart_irq_save(void)
{
    uint32_t primask;
    __asm__ volatile("mrs %0, primask\n\tcpsid i" : "=r"(primask) : : "memory");
    return primask;
}

/* cppcheck-suppress misra-c2012-2.7 ; primask is the asm statement's input operand (msr primask, %0); cppcheck does not read asm operands */
static inline void marv_uart_irq_restore(uint32_t primask)
{
    __asm__ volatile("msr primask, %0" : : "r"(primask) : "memory");
}

/* Empty rings, zero counters (interrupts of the UART must be off). */
void marv_uart_reset_state(void);
/* Interrupt side: store a received byte; 0 when the ring was full (byte dropped, counted). */
int marv_uart_rx_put(uint8_t b);
/* Interrupt side: 1 when the RX ring has no room; the driver then leaves the byte in the UART,
 * masks its receive interrupt and calls marv_uart_rx_hold(). */
int marv_uart_rx_full(void);
void marv_uart_rx_hold(void);
/* Interrupt side (or with interrupts masked): next byte to send; 0 when the ring is empty. */
int marv_uart_tx_get(uint8_t *b);

/* Driver: start the transmitter if it is idle and bytes wait (called with interrupts masked,
 * from marv_uart_write). */
void marv_uart_hw_kick(void);
/* Driver: the part of marv_uart_service() that depends on the hardware (masked). */
void marv_uart_hw_service(void);
/* Driver: unmask the receive interrupt after a hold, and take what waits in the UART while the
 * ring has room (called with interrupts masked, by marv_uart_read() once it made room). */
void marv_uart_hw_rx_resume(void);

/* NVIC helpers (the same registers on armv6-m and armv7-m). */
void marv_uart_nvic_enable(uint32_t irq, uint8_t priority);
void marv_uart_nvic_disable(uint32_t irq);

#endif /* MARV_UART_INTERNAL_H */
