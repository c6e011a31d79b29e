/* Board-independent half of the UART HAL: the two rings, the counters, read and write.
 * See include/marv_uart.h and src/uart_internal.h. */
#include <stddef.h>
#include <stdint.h>

#include "marv_uart.h"
#include "uart_internal.h"

#define NVIC_ISER0 ((volatile uint32_t *)0xE000E100u)
#define NVIC_ICER0 ((volatile uint32_t *)0xE000E180u)
#define NVIC_ICPR0 ((volatile uint32_t *)0xE000E280u)
#define NVIC_IPR0 ((volatile uint32_t *)0xE000E400u)

marv_uart_state marv_uart_g;

void marv_uart_reset_state(void)
{
    marv_uart_g.rx_head = 0u;
    marv_uart_g.rx_tail = 0u;
    marv_uart_g.tx_head = 0u;
    marv_uart_g.tx_tail = 0u;
    marv_uart_g.stats.rx_bytes = 0u;
    marv_uart_g.stats.tx_bytes = 0u;
    marv_uart_g.stats.rx_overruns = 0u;
    marv_uart_g.stats.rx_ring_overflows = 0u;
    marv_uart_g.stats.rx_errors = 0u;
    marv_uart_g.stats.tx_refused = 0u;
    marv_uart_g.stats.irqs = 0u;
    marv_uart_g.stats.tx_kicks = 0u;
    marv_uart_g.stats.rx_holds = 0u;
    marv_uart_g.rx_held = 0u;
}

int marv_uart_rx_full(void)
{
    return (marv_uart_g.rx_head - marv_uart_g.rx_tail) >= MARV_UART_RX_RING;
}

void marv_uart_rx_hold(void)
{
    if (!marv_uart_g.rx_held) {
        marv_uart_g.rx_held = 1u;
        marv_uart_g.stats.rx_holds++;
    }
}

int marv_uart_rx_put(uint8_t b)
{
    const uint32_t head = marv_uart_g.rx_head;
    if (head - marv_uart_g.rx_tail >= MARV_UART_RX_RING) {
        marv_uart_g.stats.rx_ring_overflows++;
        return 0;
    }
    marv_uart_g.rx[head & (MARV_UART_RX_RING - 1u)] = b;
    MARV_UART_BARRIER();
    marv_uart_g.rx_head = head + 1u;
    marv_uart_g.stats.rx_bytes++;
    return 1;
}

int marv_uart_tx_get(uint8_t *b)
{
    const uint32_t tail = marv_uart_g.tx_tail;
    if (tail == marv_uart_g.tx_head) {
        return 0;
    }
    MARV_UART_BARRIER(); /* the byte was written before tx_head */
    *b = marv_uart_g.tx[tail & (MARV_UART_TX_RING - 1u)];
    MARV_UART_BARRIER();
    marv_uart_g.tx_tail = tail + 1u;
    return 1;
}

size_t marv_uart_write(const uint8_t *data, size_t n)
{
    uint32_t head = marv_uart_g.tx_head;
    const uint32_t room = MARV_UART_TX_RING - (head - marv_uart_g.tx_tail);
    size_t i;
    size_t k = n;
    uint32_t primask;
    if (data == NULL || n == 0u) {
        return 0u;
    }
    if (k > room) {
        k = room;
        marv_uart_g.stats.tx_refused += (uint32_t)(n - k);
    }
    for (i = 0u; i < k; ++i) {
        marv_uart_g.tx[head & (MARV_UART_TX_RING - 1u)] = data[i];
        ++head;
    }
    MARV_UART_BARRIER();
    marv_uart_g.tx_head = head;
    primask = marv_uart_irq_save();
    marv_uart_hw_kick();
    marv_uart_irq_restore(primask);
    return k;
}

size_t marv_uart_read(uint8_t *buf, size_t max)
{
    uint32_t tail = marv_uart_g.rx_tail;
    const uint32_t head = marv_uart_g.rx_head;
    size_t k = 0u;
    if (buf == NULL) {
        return 0u;
    }
    MARV_UART_BARRIER(); /* the bytes up to head were written before head */
    while (k < max && tail != head) {
        buf[k] = marv_uart_g.rx[tail & (MARV_UART_RX_RING - 1u)];
        k++;
        ++tail;
    }
    MARV_UART_BARRIER();
    marv_uart_g.rx_tail = tail;
    if (k > 0u && marv_uart_g.rx_held) { /* room again: let the held bytes in */
        const uint32_t primask = marv_uart_irq_save();
        marv_uart_g.rx_held = 0u;
        marv_uart_hw_rx_resume();
        marv_uart_irq_restore(primask);
    }
    return k;
}

size_t marv_uart_rx_available(void)
{
    return (size_t)(marv_uart_g.rx_head - marv_uart_g.rx_tail);
}

size_t marv_uart_tx_free(void)
{
    return (size_t)(MARV_UART_TX_RING - (marv_uart_g.tx_head - marv_uart_g.tx_tail));
}

size_t marv_uart_tx_pending(void)
{
    return (size_t)(marv_uart_g.tx_head - marv_uart_g.tx_tail);
}

void marv_uart_service(void)
{
    const uint32_t primask = marv_uart_irq_save();
    marv_uart_hw_service();
    marv_uart_irq_restore(primask);
}

void marv_uart_get_stats(marv_uart_stats *out)
{
    uint32_t primask;
    if (out == NULL) {
        return;
    }
    primask = marv_uart_irq_save(); /* a coherent snapshot */
    out->rx_bytes = marv_uart_g.stats.rx_bytes;
    out->tx_bytes = marv_uart_g.stats.tx_bytes;
    out->rx_overruns = marv_uart_g.stats.rx_overruns;
    out->rx_ring_overflows = marv_uart_g.stats.rx_ring_overflows;
    out->rx_errors = marv_uart_g.stats.rx_errors;
    out->tx_refused = marv_uart_g.stats.tx_refused;
    out->irqs = marv_uart_g.stats.irqs;
    out->tx_kicks = marv_uart_g.stats.tx_kicks;
    out->rx_holds = marv_uart_g.stats.rx_holds;
    marv_uart_irq_restore(primask);
}

void marv_uart_nvic_enable(uint32_t irq, uint8_t priority)
{
    /* IPR is word-accessed (armv6-m allows nothing else); the top bits hold the priority */
    /* cppcheck-suppress misra-c2012-11.4 ; NVIC register of the Armv6-M/Armv7-M System Control Space (fixed address from the Architecture Reference Manual) */
    volatile uint32_t *ipr = &NVIC_IPR0[irq >> 2];
    const uint32_t shift = 8u * (irq & 3u);
    *ipr = (*ipr & ~(0xFFu << shift)) | ((uint32_t)priority << shift);
    /* cppcheck-suppress misra-c2012-11.4 ; NVIC register of the Armv6-M/Armv7-M System Control Space (fixed address from the Architecture Reference Manual) */
    NVIC_ICPR0[irq >> 5] = 1u << (irq & 31u);
    /* cppcheck-suppress misra-c2012-11.4 ; NVIC register of the Armv6-M/Armv7-M System Control Space (fixed address from the Architecture Reference Manual) */
    NVIC_ISER0[irq >> 5] = 1u << (irq & 31u);
}

void marv_uart_nvic_disable(uint32_t irq)
{
    /* cppcheck-suppress misra-c2012-11.4 ; NVIC register of the Armv6-M/Armv7-M System Control Space (fixed address from the Architecture Reference Manual) */
    NVIC_ICER0[irq >> 5] = 1u << (irq & 31u);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
}
