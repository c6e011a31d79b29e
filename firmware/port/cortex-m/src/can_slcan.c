/* CAN HAL back-end (b): SLCAN (Lawicel ASCII) over the board's UART. See marv_can_hal.h.
 *
 * The microcontroller is the SLCAN *device* on its serial line, as a USB-CAN adapter is: the
 * host (marv_sim live --bus slcan:DEV, slcand, python-can) sends C / Sn / O, then frame lines;
 * this back-end answers the commands (core module marv_slcan: one dialect for every port) and
 * hands the frames to the application as if they came from a CAN bus; frames the application
 * sends go to the host as frame lines while the channel is open. A board without a CAN
 * controller talks to the rest of the robot this way over a USB-serial link.
 *
 * The channel starts open (MARV_SLCAN_DEV_START_OPEN): a host that sends no commands gets the
 * frames at once; C / Sn / O from a host close and reopen it as on an adapter.
 *
 * Receive: marv_can_receive() takes bytes out of the UART's receive ring, assembles lines,
 * answers commands at once, and returns the first frame that passes the acceptance filter.
 * Transmit: a frame line goes into the UART's transmit ring whole, or not at all
 * (MARV_CAN_E_BUSY when it does not fit, as a CAN controller whose mailboxes are full).
 */
#include <stddef.h>
#include <string.h>

#include "marv/marv_slcan.h"
#include "marv_can_hal.h"
#include "marv_port.h"
#include "marv_uart.h"

#ifndef MARV_FW_UART_BAUD
#define MARV_FW_UART_BAUD 115200u
#endif

typedef struct {
    int ready;
    marv_can_config cfg;
    marv_slcan_rx rx;
    marv_slcan_device dev;
    marv_can_stats stats;
    uint8_t pending[64]; /* bytes read from the UART, not fed yet */
    size_t pending_n;
    size_t pending_off;
} slcan_hal;

static slcan_hal g_hal;

int marv_can_init(const marv_can_config *cfg)
{
    marv_slcan_device_config dc;
    int code;
    if (cfg == NULL) {
        return MARV_CAN_E_NULL;
    }
    code = marv_slcan_bitrate_code(cfg->bitrate);
    if (code < 0) {
        return MARV_CAN_E_PARAM;
    }
    (void)memset(&g_hal, 0, sizeof(g_hal));
    g_hal.cfg = *cfg;
    if (marv_slcan_rx_init(&g_hal.rx) != MARV_OK ||
        marv_slcan_device_default_config(&dc) != MARV_OK) {
        return MARV_CAN_E_HW;
    }
    dc.bitrate_code = code; /* a host may still send its own S command */
    /* The serial line is this node's bus: frames flow from power-up, whether or not the
     * host opens the channel (marv_sim live does not; slcand and python-can send C, Sn, O,
     * which close and reopen it). */
    dc.options |= MARV_SLCAN_DEV_START_OPEN;
    if (marv_slcan_device_init(&g_hal.dev, &dc) != MARV_OK) {
        return MARV_CAN_E_HW;
    }
    if (marv_uart_init(MARV_FW_UART_BAUD) != MARV_UART_OK) {
        return MARV_CAN_E_HW;
    }
    g_hal.ready = 1;
    return MARV_CAN_OK;
}

static int id_ok(const marv_can_hal_frame *f)
{
    return f->extended ? f->id <= MARV_CAN_EXT_ID_MAX : f->id <= MARV_CAN_STD_ID_MAX;
}

int marv_can_send(const marv_can_hal_frame *frame)
{
    marv_can_frame f;
    char line[MARV_SLCAN_OUT_MAX];
    size_t len = 0u;
    uint32_t flags;
    int rc;
    if (frame == NULL) {
        return MARV_CAN_E_NULL;
    }
    if (!g_hal.ready) {
        return MARV_CAN_E_NOT_INIT;
    }
    if (frame->dlc > 8u || !id_ok(frame)) {
        return MARV_CAN_E_PARAM;
    }
    (void)memset(&f, 0, sizeof(f));
    f.id = frame->id;
    f.len = frame->dlc;
    (void)memcpy(f.data, frame->data, frame->dlc);
    flags = (frame->extended ? MARV_SLCAN_F_EXT : 0u) | (frame->rtr ? MARV_SLCAN_F_RTR : 0u);
    rc = marv_slcan_device_format(&g_hal.dev, &f, flags, marv_port_millis(), line, sizeof(line),
                                  &len);
    if (rc == MARV_SLCAN_E_CLOSED) {
        return MARV_CAN_E_CLOSED;
    }
    if (rc != MARV_OK) {
        return MARV_CAN_E_PARAM;
    }
    if (marv_uart_tx_free() < len) {
        g_hal.stats.tx_busy++;
        return MARV_CAN_E_BUSY;
    }
    (void)marv_uart_write((const uint8_t *)line, len);
    g_hal.stats.tx_frames++;
    return MARV_CAN_OK;
}

static int passes(const marv_can_hal_frame *f)
{
    return (f->id & g_hal.cfg.filter_mask) == (g_hal.cfg.filter_id & g_hal.cfg.filter_mask);
}

static void reply(const marv_slcan_event *ev)
{
    if (ev->reply_len > 0u) {
        (void)marv_uart_write((const uint8_t *)ev->reply, ev->reply_len);
    }
}

/* Feed waiting bytes until a frame that passes the filter comes out (1) or none is left (0). */
static int pump(marv_can_hal_frame *out)
{
    for (;;) {
        size_t used = 0u;
        int ev;
        if (g_hal.pending_off >= g_hal.pending_n) {
            g_hal.pending_n = marv_uart_read(g_hal.pending, sizeof(g_hal.pending));
            g_hal.pending_off = 0u;
            if (g_hal.pending_n == 0u) {
                return 0;
            }
        }
        ev = marv_slcan_rx_feed(&g_hal.rx, &g_hal.pending[g_hal.pending_off],
                                g_hal.pending_n - g_hal.pending_off, &used);
        g_hal.pending_off += used;
        if (ev == MARV_SLCAN_RX_LINE) {
            marv_slcan_event e;
            if (marv_slcan_device_handle(&g_hal.dev, g_hal.rx.line, g_hal.rx.len, &e) != MARV_OK) {
                continue;
            }
            reply(&e);
            if (e.kind == MARV_SLCAN_EV_FRAME) {
                marv_can_hal_frame f;
                (void)memset(&f, 0, sizeof(f));
                f.id = e.frame.id;
                f.dlc = e.frame.len;
                f.extended = (uint8_t)((e.flags & MARV_SLCAN_F_EXT) ? 1u : 0u);
                f.rtr = (uint8_t)((e.flags & MARV_SLCAN_F_RTR) ? 1u : 0u);
                (void)memcpy(f.data, e.frame.data, sizeof(f.data));
                if (!passes(&f)) {
                    g_hal.stats.rx_filtered++;
                    continue;
                }
                g_hal.stats.rx_frames++;
                *out = f;
                return 1;
            }
        }
    }
}

int marv_can_receive(marv_can_hal_frame *frame, uint32_t timeout_ms)
{
    const uint32_t t0 = marv_port_millis();
    if (frame == NULL) {
        return MARV_CAN_E_NULL;
    }
    if (!g_hal.ready) {
        return MARV_CAN_E_NOT_INIT;
    }
    for (;;) {
        marv_uart_service();
        if (pump(frame) != 0) {
            return MARV_CAN_OK;
        }
        if (marv_port_millis() - t0 >= timeout_ms) {
            return MARV_CAN_E_TIMEOUT;
        }
        marv_port_idle(); /* the UART's receive interrupt or SysTick wakes us */
    }
}

void marv_can_get_stats(marv_can_stats *stats)
{
    marv_uart_stats u;
    if (stats == NULL) {
        return;
    }
    *stats = g_hal.stats;
    marv_uart_get_stats(&u);
    stats->overruns = u.rx_overruns + u.rx_ring_overflows;
}

int marv_can_link_open(void)
{
    return g_hal.ready && g_hal.dev.state != MARV_SLCAN_CLOSED;
}

uint32_t marv_can_tx_pending(void)
{
    return (uint32_t)marv_uart_tx_pending();
}

uint32_t marv_can_rx_pending(void)
{
    return (uint32_t)(marv_uart_rx_available() + (g_hal.pending_n - g_hal.pending_off));
}
