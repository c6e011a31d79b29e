/* Emulator implementation of marv_can_hal.h: a loopback bus. Every frame sent is queued on the
 * receive side (as if echoed by another node); marv_can_emu_inject() queues a frame "from the
 * bus". Acceptance filter, queue overrun and the receive timeout behave as on a controller.
 * The ring buffer is single-producer/single-consumer; inject/send may be called from an
 * interrupt handler while the main loop receives (indices are written after the data). */
#include "marv_can_hal.h"

#include <stddef.h>
#include <string.h>

#include "marv_port.h"

typedef struct {
    marv_can_config cfg;
    marv_can_hal_frame ring[MARV_CAN_EMU_DEPTH];
    volatile uint32_t head; /* next slot to write (free-running) */
    volatile uint32_t tail; /* next slot to read (free-running) */
    marv_can_stats stats;
    int ready;
} can_emu;

static can_emu g_can;

static int frame_valid(const marv_can_hal_frame *f)
{
    if (f->dlc > 8u || f->extended > 1u || f->rtr > 1u) {
        return 0;
    }
    return f->id <= (f->extended ? MARV_CAN_EXT_ID_MAX : MARV_CAN_STD_ID_MAX);
}

int marv_can_init(const marv_can_config *cfg)
{
    if (cfg == NULL) {
        return MARV_CAN_E_NULL;
    }
    if (cfg->bitrate != 125000u && cfg->bitrate != 250000u && cfg->bitrate != 500000u &&
        cfg->bitrate != 1000000u) {
        return MARV_CAN_E_PARAM;
    }
    (void)memset(&g_can, 0, sizeof(g_can));
    g_can.cfg = *cfg;
    g_can.ready = 1;
    return MARV_CAN_OK;
}

static int enqueue(const marv_can_hal_frame *f)
{
    const uint32_t head = g_can.head;
    if ((f->id & g_can.cfg.filter_mask) != (g_can.cfg.filter_id & g_can.cfg.filter_mask)) {
        g_can.stats.rx_filtered++;
        return MARV_CAN_OK;
    }
    if (head - g_can.tail >= MARV_CAN_EMU_DEPTH) {
        g_can.stats.overruns++;
        return MARV_CAN_E_BUSY;
    }
    g_can.ring[head % MARV_CAN_EMU_DEPTH] = *f;
    g_can.head = head + 1u;
    g_can.stats.rx_frames++;
    return MARV_CAN_OK;
}

int marv_can_send(const marv_can_hal_frame *frame)
{
    if (frame == NULL) {
        return MARV_CAN_E_NULL;
    }
    if (!g_can.ready) {
        return MARV_CAN_E_NOT_INIT;
    }
    if (!frame_valid(frame)) {
        return MARV_CAN_E_PARAM;
    }
    g_can.stats.tx_frames++;
    /* The frame is on the (emulated) bus; a full receive queue loses the echo, not the send. */
    (void)enqueue(frame);
    return MARV_CAN_OK;
}

int marv_can_emu_inject(const marv_can_hal_frame *frame)
{
    if (frame == NULL) {
        return MARV_CAN_E_NULL;
    }
    if (!g_can.ready) {
        return MARV_CAN_E_NOT_INIT;
    }
    if (!frame_valid(frame)) {
        return MARV_CAN_E_PARAM;
    }
    return enqueue(frame);
}

int marv_can_receive(marv_can_hal_frame *frame, uint32_t timeout_ms)
{
    const uint32_t start = marv_port_millis();
    if (frame == NULL) {
        return MARV_CAN_E_NULL;
    }
    if (!g_can.ready) {
        return MARV_CAN_E_NOT_INIT;
    }
    while (g_can.tail == g_can.head) {
        if ((uint32_t)(marv_port_millis() - start) >= timeout_ms) {
            return MARV_CAN_E_TIMEOUT;
        }
        marv_port_idle(); /* the 1 ms SysTick wakes us */
    }
    *frame = g_can.ring[g_can.tail % MARV_CAN_EMU_DEPTH];
    g_can.tail = g_can.tail + 1u;
    return MARV_CAN_OK;
}

void marv_can_get_stats(marv_can_stats *stats)
{
    if (stats != NULL) {
        *stats = g_can.stats;
    }
}

int marv_can_link_open(void)
{
    return g_can.ready;
}

uint32_t marv_can_tx_pending(void)
{
    return 0u; /* a loopback: every frame is on the "bus" at once */
}

uint32_t marv_can_rx_pending(void)
{
    return g_can.head - g_can.tail;
}
