/* marv_slcan_echo: the core's SLCAN device (marv/marv_slcan.h) on the board's UART, with a
 * stand-in for the CAN bus that answers every frame.
 *
 * The image behaves like a USB-CAN adapter (Lawicel) whose bus holds one other node: the host
 * sets it up (C, S6, O; V/N/F answered, see the table in marv_slcan.h) and every data frame it
 * sends "onto the bus" comes back as a frame with identifier + 1 (modulo the id width, the
 * frame format kept) and every data byte inverted; a remote request comes back as a remote
 * request with id + 1 and the same DLC. Accepted frames are acknowledged "z\r" / "Z\r" first
 * (MARV_SLCAN_DEV_ACK_FRAMES), as a Lawicel adapter does in auto-poll mode. The host test
 * (tests/cross/slcan_echo_host.c) checks every answer and measures the round trip.
 *
 * Loop: take received bytes from the UART's RX ring (filled by the RX interrupt), feed them to
 * the line receiver, answer each line; then sleep in WFI until the next interrupt (UART or the
 * 1 ms SysTick). Flow control towards the host: a line is only taken in when the TX ring has
 * room for its answers (2 lines), so no answer is ever cut; meanwhile bytes wait in the RX ring
 * (an overflow there would be counted and reported in the F status as data overrun).
 * The sleep is taken with interrupts masked (cpsid i; check; wfi; cpsie i), so a byte that
 * arrives between the check and the WFI wakes the core at once instead of a millisecond later.
 *
 * Output through semihosting: one banner line at start (run qemu with
 * -semihosting-config enable=on,target=native). The image never ends by itself.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "marv/marv_slcan.h"
#include "marv_port.h"
#include "marv_semihost.h"
#include "marv_uart.h"

#ifndef MARV_SLCAN_ECHO_BAUD
#define MARV_SLCAN_ECHO_BAUD 115200u
#endif
#ifndef MARV_CPU_NAME
#define MARV_CPU_NAME "?"
#endif
#ifndef MARV_BOARD_NAME
#define MARV_BOARD_NAME "?"
#endif

#define ANSWER_ROOM (2u * MARV_SLCAN_OUT_MAX) /* acknowledgement + echo frame */
/* Busy time after each frame, microseconds (0: none). The busy variant of the test sets it to
 * keep the main loop away from the RX ring while bytes arrive, as a long control step does. */
#ifndef MARV_SLCAN_ECHO_BUSY_US
#define MARV_SLCAN_ECHO_BUSY_US 0
#endif
#define EXIT_UART_INIT 4

static void send_text(const char *s, size_t n)
{
    (void)marv_uart_write((const uint8_t *)s, n); /* room was checked before the line */
}

/* The other node on the "bus": id + 1, data inverted. */
static void bus_answer(const marv_slcan_device *dev, const marv_can_frame *in, uint32_t flags)
{
    marv_can_frame out;
    char line[MARV_SLCAN_OUT_MAX];
    size_t n = 0u;
    const uint32_t mask = (flags & MARV_SLCAN_F_EXT) != 0u ? 0x1FFFFFFFu : 0x7FFu;
    (void)memset(&out, 0, sizeof out);
    out.id = (in->id + 1u) & mask;
    out.len = in->len;
    if ((flags & MARV_SLCAN_F_RTR) == 0u) {
        size_t i;
        for (i = 0u; i < in->len; ++i) {
            out.data[i] = (uint8_t)~in->data[i];
        }
    }
    if (marv_slcan_device_format(dev, &out, flags, marv_port_millis(), line, sizeof line,
                                 &n) == MARV_OK) {
        send_text(line, n);
    }
}

static void handle_line(marv_slcan_device *dev, const char *line, size_t len)
{
    marv_slcan_event ev;
    if (marv_slcan_device_handle(dev, line, len, &ev) != MARV_OK) {
        return;
    }
    if (ev.reply_len > 0u) {
        send_text(ev.reply, ev.reply_len);
    }
    if (ev.kind == MARV_SLCAN_EV_FRAME) {
        bus_answer(dev, &ev.frame, ev.flags);
#if MARV_SLCAN_ECHO_BUSY_US > 0
        {
            uint64_t t0, t;
            (void)marv_port_clock_us(&t0);
            do {
                (void)marv_port_clock_us(&t);
            } while (t - t0 < (uint64_t)MARV_SLCAN_ECHO_BUSY_US);
        }
#endif
    }
}

/* Losses in the UART since the last look go into the F status (data overrun). */
static void report_losses(marv_slcan_device *dev, uint32_t *seen)
{
    marv_uart_stats st;
    uint32_t lost;
    marv_uart_get_stats(&st);
    lost = st.rx_overruns + st.rx_ring_overflows + st.rx_errors;
    if (lost != *seen) {
        (void)marv_slcan_device_set_status(dev, MARV_SLCAN_STATUS_OVERRUN);
        *seen = lost;
    }
}

/* cppcheck-suppress misra-c2012-8.6 ; each image links exactly one main (marv_slcan_echo.elf slcan_echo_main.c, marv_fw*.elf fw_main.c, marv_replay.elf replay_main.c; firmware/port/cortex-m/CMakeLists.txt); cppcheck analyses all files as one program and sees three */
int main(void)
{
    marv_slcan_rx rx;
    marv_slcan_device dev;
    marv_slcan_device_config cfg;
    marv_line out;
    uint8_t chunk[32];
    size_t clen = 0u;
    size_t cpos = 0u;
    uint32_t lost_seen = 0u;
    int rc;

    marv_port_init();
    rc = marv_uart_init(MARV_SLCAN_ECHO_BAUD);
    marv_line_clear(&out);
    if (rc != MARV_UART_OK) {
        marv_line_str(&out, "marv_slcan_echo: marv_uart_init failed: ");
        marv_line_i32(&out, rc);
        marv_line_flush(&out);
        return EXIT_UART_INIT;
    }
    (void)marv_slcan_rx_init(&rx);
    (void)marv_slcan_device_default_config(&cfg);
    cfg.options = MARV_SLCAN_DEV_ACK_FRAMES;
    (void)memcpy(cfg.serial, "ECHO", 5u);
    (void)marv_slcan_device_init(&dev, &cfg);

    marv_line_str(&out, "marv_slcan_echo: " MARV_BOARD_NAME " (" MARV_CPU_NAME "), UART ");
    marv_line_u32(&out, MARV_SLCAN_ECHO_BAUD);
    marv_line_str(&out, " 8N1, SLCAN device ready (rings: rx ");
    marv_line_u32(&out, MARV_UART_RX_RING);
    marv_line_str(&out, " B, tx ");
    marv_line_u32(&out, MARV_UART_TX_RING);
    marv_line_str(&out, " B)");
    marv_line_flush(&out);

    for (;;) {
        int ready;
        marv_uart_service();
        report_losses(&dev, &lost_seen);
        if (cpos == clen) {
            clen = marv_uart_read(chunk, sizeof chunk);
            cpos = 0u;
        }
        if (cpos < clen && marv_uart_tx_free() >= ANSWER_ROOM) {
            size_t used = 0u;
            const int e = marv_slcan_rx_feed(&rx, &chunk[cpos], clen - cpos, &used);
            cpos += used;
            if (e == MARV_SLCAN_RX_LINE) {
                handle_line(&dev, rx.line, rx.len);
            } else if (e == MARV_SLCAN_RX_OVERLONG) {
                dev.errors++;
                send_text("\a", 1u);
            } else {
                /* MARV_SLCAN_RX_NONE or _BEL: no complete line, nothing to answer */
            }
            continue; /* a BEL from the host: nothing to answer */
        }
        /* nothing to do until an interrupt: bytes arrive, or the TX ring drains */
        __asm__ volatile("cpsid i" ::: "memory");
        /* cppcheck-suppress misra-c2012-10.6 ; both operands of the conditional are such comparisons (int 0 or 1); the int flag gets exactly 0 or 1 */
        /* cppcheck-suppress misra-c2012-10.3 ; the value of a C99 comparison (int 0 or 1) stored unchanged in an int flag: marv keeps its flags as int 0/1 throughout its interfaces, not bool */
        ready = (cpos < clen) ? (marv_uart_tx_free() >= ANSWER_ROOM)
                              : (marv_uart_rx_available() > 0u);
        if (!ready) {
            marv_port_idle(); /* WFI wakes on a pending interrupt even while masked */
        }
        __asm__ volatile("cpsie i" ::: "memory");
    }
}
