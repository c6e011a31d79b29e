/* libFuzzer target: the SLCAN (Lawicel ASCII) codec of marv_slcan: the line receiver, the frame
 * line decoder/scanner, the device side and the formatter, on arbitrary bytes.
 *
 * The input is used four ways:
 *  1. the bytes go through a marv_slcan_rx in feeds whose sizes come from the input itself
 *     (byte 0), as from a serial line; every complete line goes to
 *  2. marv_slcan_decode / _parse / _scan (the host's view) and
 *  3. a marv_slcan_device (the adapter's view; its options and bit rate from byte 1);
 *  4. the whole input, as one line, to the decoder and the scanner (bytes the receiver would
 *     have cut: '\r', '\n', BEL), and its first 14 bytes as a frame to format.
 * Invariants (a violation aborts, see fuzz_check.h):
 *  - receiver: events in range, bytes used 1..n per event (n with none), the line
 *    NUL-terminated at len < MARV_SLCAN_LINE_MAX with no terminator or BEL in it, counters
 *    never decrease, and every byte fed is consumed; fed one byte at a time, the same bytes
 *    give the same events at the same bytes and the same counters.
 *  - a decoded frame: DLC <= 8, identifier <= 0x7FF ('t', 'r') or <= 0x1FFFFFFF ('T', 'R'),
 *    flags EXT/RTR only and matching the letter, data beyond the DLC (all of it for RTR) zero,
 *    time stamp -1 or 0..0xFFFF; nothing written on an error; parse agrees with decode.
 *  - round trip: formatting the decoded frame (with its time stamp) gives the line back
 *    (hex digits upper-cased), and that decodes to the same frame; any frame with DLC <= 8
 *    and id <= 0x1FFFFFFF formats, parses back to itself, and needs exactly its length + 1
 *    bytes of buffer; other frames do not format.
 *  - scan: a frame at offset 0 when decode takes the line, else at a frame-start letter whose
 *    rest decodes to the same frame; its error is decode's at offset 0.
 *  - device: the event kind and reply consistent (BEL for errors, frames only on an open
 *    channel, ACKs as configured), the reply NUL-terminated and short, counters and state
 *    consistent; a frame the device takes formats back for the host. */
#include <ctype.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_check.h"
#include "marv/marv_slcan.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int is_frame_letter(char c) { return c == 't' || c == 'T' || c == 'r' || c == 'R'; }

static void check_frame(const marv_can_frame *f, uint32_t flags, char letter)
{
    size_t i;
    const int ext = (flags & MARV_SLCAN_F_EXT) != 0u;
    const int rtr = (flags & MARV_SLCAN_F_RTR) != 0u;
    FUZZ_CHECK((flags & ~(MARV_SLCAN_F_EXT | MARV_SLCAN_F_RTR)) == 0u, "flags 0x%X",
               (unsigned)flags);
    FUZZ_CHECK(f->len <= 8u, "decoded DLC %u", (unsigned)f->len);
    FUZZ_CHECK(ext ? f->id <= 0x1FFFFFFFu : f->id <= 0x7FFu, "id 0x%X with flags 0x%X",
               (unsigned)f->id, (unsigned)flags);
    if (letter != 0) {
        FUZZ_CHECK(ext == (letter == 'T' || letter == 'R') && rtr == (letter == 'r' || letter == 'R'),
                   "flags 0x%X for a '%c' line", (unsigned)flags, letter);
    }
    for (i = rtr ? 0u : f->len; i < 8u; ++i) {
        FUZZ_CHECK(f->data[i] == 0u, "data[%u] = 0x%02X beyond DLC %u%s", (unsigned)i,
                   (unsigned)f->data[i], (unsigned)f->len, rtr ? " (RTR)" : "");
    }
}

static int same_frame(const marv_can_frame *a, const marv_can_frame *b)
{
    return a->id == b->id && a->len == b->len && memcmp(a->data, b->data, 8u) == 0;
}

/* An encoded frame parses back to itself (and formats canonically). */
static void round_trip(const marv_can_frame *f, uint32_t flags, int32_t ts, const char *line,
                       size_t len)
{
    char buf[MARV_SLCAN_OUT_MAX + 8];
    marv_can_frame g;
    uint32_t gflags = 0xFFu;
    int32_t gts = -2;
    size_t k, i;
    k = ts >= 0 ? marv_slcan_format_ts(f, flags, (uint32_t)ts, buf, sizeof buf)
                : marv_slcan_format(f, flags, buf, sizeof buf);
    FUZZ_CHECK(k >= 2u && k <= MARV_SLCAN_FRAME_CHARS_MAX + 1u, "format gave %u characters",
               (unsigned)k);
    FUZZ_CHECK(buf[k - 1u] == '\r' && buf[k] == '\0' && strlen(buf) == k, "format: no \\r/NUL");
    FUZZ_CHECK(marv_slcan_decode(buf, k - 1u, &g, &gflags, &gts) == MARV_OK,
               "formatted line '%.*s' does not decode", (int)(k - 1u), buf);
    FUZZ_CHECK(same_frame(f, &g) && gflags == (flags & (MARV_SLCAN_F_EXT | MARV_SLCAN_F_RTR)) &&
                   gts == ts,
               "round trip of '%.*s': id 0x%X/0x%X len %u/%u flags %u/%u ts %d/%d",
               (int)(k - 1u), buf, (unsigned)f->id, (unsigned)g.id, (unsigned)f->len,
               (unsigned)g.len, (unsigned)flags, (unsigned)gflags, (int)ts, (int)gts);
    if (line != NULL) {
        /* the line it came from, up to the case of the hex digits */
        FUZZ_CHECK(k - 1u == len, "'%.*s' formats back with %u characters", (int)len, line,
                   (unsigned)(k - 1u));
        FUZZ_CHECK(buf[0] == line[0], "'%.*s' formats back as '%c'", (int)len, line, buf[0]);
        for (i = 1u; i < len; ++i) {
            FUZZ_CHECK(buf[i] == (char)toupper((unsigned char)line[i]),
                       "'%.*s' formats back as '%.*s'", (int)len, line, (int)len, buf);
        }
    }
    /* exactly the length + 1 bytes of buffer are needed */
    {
        char small[MARV_SLCAN_OUT_MAX + 8];
        const size_t k2 = ts >= 0 ? marv_slcan_format_ts(f, flags, (uint32_t)ts, small, k)
                                  : marv_slcan_format(f, flags, small, k);
        const size_t k3 = ts >= 0 ? marv_slcan_format_ts(f, flags, (uint32_t)ts, small, k + 1u)
                                  : marv_slcan_format(f, flags, small, k + 1u);
        FUZZ_CHECK(k2 == 0u && k3 == k, "buffer of %u/%u bytes: %u/%u", (unsigned)k,
                   (unsigned)(k + 1u), (unsigned)k2, (unsigned)k3);
    }
}

/* A line as the host decodes it. */
static void host_line(const char *line, size_t len)
{
    marv_can_frame f, g, sentinel;
    uint32_t flags = 0xABu;
    int32_t ts = -7;
    size_t skipped = 999u;
    int rc, rc_scan, p;
    memset(&sentinel, 0x5A, sizeof sentinel);
    f = sentinel;
    rc = marv_slcan_decode(line, len, &f, &flags, &ts);
    FUZZ_CHECK(rc == MARV_OK || rc == MARV_SLCAN_E_LENGTH || rc == MARV_SLCAN_E_TYPE ||
                   rc == MARV_SLCAN_E_HEX || rc == MARV_SLCAN_E_ID || rc == MARV_SLCAN_E_DLC,
               "decode returned %d", rc);
    p = marv_slcan_parse(line, len, &g, NULL);
    FUZZ_CHECK(p == (rc == MARV_OK), "parse %d, decode %d", p, rc);
    if (rc == MARV_OK) {
        FUZZ_CHECK(ts >= -1 && ts <= 0xFFFF, "time stamp %d", (int)ts);
        check_frame(&f, flags, line[0]);
        FUZZ_CHECK(same_frame(&f, &g), "parse and decode disagree");
        round_trip(&f, flags, ts, line, len);
    } else {
        FUZZ_CHECK(memcmp(&f, &sentinel, sizeof f) == 0 && flags == 0xABu && ts == -7,
                   "decode error %d wrote its outputs", rc);
    }
    rc_scan = marv_slcan_scan(line, len, &g, &flags, &skipped);
    if (rc == MARV_OK) {
        FUZZ_CHECK(rc_scan == MARV_OK && skipped == 0u && same_frame(&f, &g),
                   "scan of a valid line: %d, skipped %u", rc_scan, (unsigned)skipped);
    } else if (rc_scan == MARV_OK) {
        marv_can_frame h;
        uint32_t hflags = 0u;
        FUZZ_CHECK(skipped > 0u && skipped < len && is_frame_letter(line[skipped]),
                   "scan found a frame at %u of %u", (unsigned)skipped, (unsigned)len);
        FUZZ_CHECK(marv_slcan_decode(line + skipped, len - skipped, &h, &hflags, NULL) ==
                           MARV_OK &&
                       same_frame(&g, &h) && hflags == flags,
                   "scan's frame at %u does not decode the same", (unsigned)skipped);
        check_frame(&g, flags, line[skipped]);
    } else {
        FUZZ_CHECK(rc_scan == rc, "scan failed with %d, decode with %d", rc_scan, rc);
    }
}

/* A line as the adapter handles it. */
static void device_line(marv_slcan_device *d, const char *line, size_t len, uint32_t now_ms)
{
    marv_slcan_event ev;
    const marv_slcan_device before = *d;
    int rc;
    memset(&ev, 0x77, sizeof ev);
    rc = marv_slcan_device_handle(d, line, len, &ev);
    FUZZ_CHECK(rc == MARV_OK, "device_handle returned %d", rc);
    FUZZ_CHECK(ev.reply_len < MARV_SLCAN_REPLY_MAX && ev.reply[ev.reply_len] == '\0' &&
                   strlen(ev.reply) == ev.reply_len,
               "reply of %u characters not NUL-terminated", (unsigned)ev.reply_len);
    FUZZ_CHECK(d->state == MARV_SLCAN_CLOSED || d->state == MARV_SLCAN_OPEN ||
                   d->state == MARV_SLCAN_LISTEN,
               "state %d", d->state);
    FUZZ_CHECK(d->bitrate_code >= -1 && d->bitrate_code <= MARV_SLCAN_BITRATE_BTR,
               "bit rate code %d", d->bitrate_code);
    FUZZ_CHECK(d->state == MARV_SLCAN_CLOSED || d->bitrate_code >= 0, "open without a bit rate");
    FUZZ_CHECK(d->frames >= before.frames && d->commands >= before.commands &&
                   d->errors >= before.errors,
               "device counters went down");
    FUZZ_CHECK(d->timestamps == 0 || d->timestamps == 1, "timestamps %d", d->timestamps);
    switch (ev.kind) {
    case MARV_SLCAN_EV_NONE:
        FUZZ_CHECK(len == 0u && ev.reply_len == 0u, "EV_NONE for a line of %u", (unsigned)len);
        break;
    case MARV_SLCAN_EV_FRAME: {
        char buf[MARV_SLCAN_OUT_MAX];
        size_t out_len = 0u;
        int frc;
        FUZZ_CHECK(before.state == MARV_SLCAN_OPEN, "frame taken in state %d", before.state);
        FUZZ_CHECK(d->frames == before.frames + 1u, "frame not counted");
        FUZZ_CHECK(ev.error == MARV_OK, "frame with error %d", ev.error);
        FUZZ_CHECK(ev.skipped < len && is_frame_letter(line[ev.skipped]),
                   "frame at offset %u", (unsigned)ev.skipped);
        check_frame(&ev.frame, ev.flags, line[ev.skipped]);
        if (d->cfg.options & MARV_SLCAN_DEV_ACK_FRAMES) {
            FUZZ_CHECK(strcmp(ev.reply, (ev.flags & MARV_SLCAN_F_EXT) ? "Z\r" : "z\r") == 0,
                       "ACK '%s'", ev.reply);
        } else {
            FUZZ_CHECK(ev.reply_len == 0u, "reply '%s' to a frame without ACKs", ev.reply);
        }
        /* the same frame back towards the host */
        frc = marv_slcan_device_format(d, &ev.frame, ev.flags, now_ms, buf, sizeof buf, &out_len);
        FUZZ_CHECK(frc == MARV_OK && out_len > 1u && buf[out_len - 1u] == '\r',
                   "device_format of a taken frame: %d", frc);
        {
            marv_can_frame g;
            uint32_t gflags = 0u;
            int32_t ts = -2;
            FUZZ_CHECK(marv_slcan_decode(buf, out_len - 1u, &g, &gflags, &ts) == MARV_OK &&
                           same_frame(&g, &ev.frame) && gflags == ev.flags &&
                           ts == (d->timestamps ? (int32_t)(now_ms % 60000u) : -1),
                       "device_format '%s' does not decode back", buf);
        }
        break;
    }
    case MARV_SLCAN_EV_COMMAND:
        FUZZ_CHECK(ev.error == MARV_OK && ev.reply_len >= 1u &&
                       ev.reply[ev.reply_len - 1u] == '\r',
                   "command answer '%s'", ev.reply);
        FUZZ_CHECK(d->commands == before.commands + 1u, "command not counted");
        FUZZ_CHECK(ev.command == line[0], "command '%c' for a line starting '%c'", ev.command,
                   line[0]);
        break;
    case MARV_SLCAN_EV_ERROR:
        FUZZ_CHECK(ev.error < 0 && strcmp(ev.reply, "\a") == 0, "error %d answer '%s'", ev.error,
                   ev.reply);
        FUZZ_CHECK(d->errors == before.errors + 1u, "error not counted");
        FUZZ_CHECK(d->state == before.state, "a refused line changed the state");
        break;
    default:
        FUZZ_CHECK(0, "event kind %d", ev.kind);
    }
    if (ev.kind != MARV_SLCAN_EV_COMMAND) {
        FUZZ_CHECK(d->state == before.state && d->bitrate_code == before.bitrate_code &&
                       d->timestamps == before.timestamps,
                   "a line that was no command changed the configuration");
    }
    if (ev.kind != MARV_SLCAN_EV_FRAME && len > 0u && is_frame_letter(line[0])) {
        FUZZ_CHECK(ev.kind == MARV_SLCAN_EV_ERROR, "frame line '%c...' as kind %d", line[0],
                   ev.kind);
    }
}

/* Any frame formats, and parses back to itself, when it is a frame at all. */
static void format_frame(const uint8_t *b, size_t n)
{
    marv_can_frame f;
    uint32_t flags;
    char buf[MARV_SLCAN_OUT_MAX];
    size_t k;
    if (n < 14u) {
        return;
    }
    memset(&f, 0, sizeof f);
    f.id = (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
    if (b[13] & 0x80u) {
        f.id &= 0x1FFFFFFFu; /* mostly frames, sometimes not */
    }
    f.len = (uint8_t)(b[4] & 0x0Fu);
    memcpy(f.data, b + 5, 8u);
    flags = b[13] & 0x7Fu;
    k = marv_slcan_format(&f, flags, buf, sizeof buf);
    if (f.len > 8u || f.id > 0x1FFFFFFFu) {
        FUZZ_CHECK(k == 0u, "formatted a frame with DLC %u id 0x%X", (unsigned)f.len,
                   (unsigned)f.id);
        return;
    }
    FUZZ_CHECK(k > 0u, "frame DLC %u id 0x%X does not format", (unsigned)f.len, (unsigned)f.id);
    {
        /* what comes back: an RTR frame has no data, a large id is extended */
        marv_can_frame expect = f;
        uint32_t eflags = flags & (MARV_SLCAN_F_EXT | MARV_SLCAN_F_RTR);
        int32_t ts = (int32_t)(((uint32_t)b[5] << 8 | b[6]) % 0x10000u);
        if (f.id > 0x7FFu) {
            eflags |= MARV_SLCAN_F_EXT;
        }
        if (eflags & MARV_SLCAN_F_RTR) {
            memset(expect.data, 0, 8u);
        } else if (f.len < 8u) {
            memset(expect.data + f.len, 0, 8u - f.len);
        }
        round_trip(&expect, eflags, -1, NULL, 0u);
        round_trip(&expect, eflags, ts, NULL, 0u);
        FUZZ_CHECK(marv_slcan_format_ts(&f, flags, 0x10000u, buf, sizeof buf) == 0u,
                   "time stamp 0x10000 formatted");
    }
}

/* The receiver's events, to compare two ways of feeding the same bytes. */
typedef struct {
    int ev;
    size_t at; /* offset of the byte that made the event */
    size_t len;
    char line[MARV_SLCAN_LINE_MAX];
} rx_event;

#define MAX_EVENTS 8192
static rx_event g_ev_a[MAX_EVENTS], g_ev_b[MAX_EVENTS];

static void log_event(rx_event *log, size_t *n, int ev, size_t at, const marv_slcan_rx *rx)
{
    rx_event *e;
    FUZZ_CHECK(*n < MAX_EVENTS, "more than %d events", MAX_EVENTS);
    e = &log[(*n)++];
    memset(e, 0, sizeof *e);
    e->ev = ev;
    e->at = at;
    if (ev == MARV_SLCAN_RX_LINE) {
        e->len = rx->len;
        memcpy(e->line, rx->line, rx->len);
    }
}

/* The same bytes one at a time: the same events at the same bytes, the same counters (a line
 * may arrive split over any number of feeds). */
static void rx_bytewise(const uint8_t *data, size_t size, const marv_slcan_rx *ref,
                        size_t n_ref)
{
    marv_slcan_rx rx;
    size_t i, n = 0u;
    FUZZ_CHECK(marv_slcan_rx_init(&rx) == MARV_OK, "rx init");
    for (i = 0u; i < size; ++i) {
        size_t used = 0u;
        const int ev = marv_slcan_rx_feed(&rx, data + i, 1u, &used);
        FUZZ_CHECK(used == 1u, "one byte fed, %u used", (unsigned)used);
        if (ev != MARV_SLCAN_RX_NONE) {
            log_event(g_ev_b, &n, ev, i, &rx);
        }
    }
    FUZZ_CHECK(n == n_ref, "%u events byte by byte, %u in chunks", (unsigned)n, (unsigned)n_ref);
    for (i = 0u; i < n; ++i) {
        const rx_event *a = &g_ev_a[i], *b = &g_ev_b[i];
        FUZZ_CHECK(a->ev == b->ev && a->at == b->at && a->len == b->len &&
                       memcmp(a->line, b->line, a->len) == 0,
                   "event %u: %d at %u '%.*s' in chunks, %d at %u '%.*s' byte by byte",
                   (unsigned)i, a->ev, (unsigned)a->at, (int)a->len, a->line, b->ev,
                   (unsigned)b->at, (int)b->len, b->line);
    }
    FUZZ_CHECK(rx.lines == ref->lines && rx.overlong == ref->overlong && rx.bels == ref->bels &&
                   rx.garbage_bytes == ref->garbage_bytes && rx.len == ref->len &&
                   rx.discarding == ref->discarding,
               "counters byte by byte %u/%u/%u/%u, in chunks %u/%u/%u/%u", rx.lines,
               rx.overlong, rx.bels, rx.garbage_bytes, ref->lines, ref->overlong, ref->bels,
               ref->garbage_bytes);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t n_events = 0u;
    marv_slcan_rx rx;
    marv_slcan_device dev;
    marv_slcan_device_config dc;
    size_t off = 0u, chunk;
    uint32_t now_ms = 0u;
    int rc;
    if (size == 0u) {
        return 0;
    }
    /* the device: options and bit rate from byte 1 */
    FUZZ_CHECK(marv_slcan_device_default_config(&dc) == MARV_OK, "device default config");
    if (size > 1u) {
        dc.options = data[1] & 0x03u;
        dc.bitrate_code = (int)((data[1] >> 2) % 10u) - 1;
    }
    rc = marv_slcan_device_init(&dev, &dc);
    if (rc == MARV_SLCAN_E_BITRATE) {
        FUZZ_CHECK((dc.options & MARV_SLCAN_DEV_START_OPEN) && dc.bitrate_code < 0,
                   "device init refused bit rate %d", dc.bitrate_code);
        dc.options &= ~MARV_SLCAN_DEV_START_OPEN;
        rc = marv_slcan_device_init(&dev, &dc);
    }
    FUZZ_CHECK(rc == MARV_OK, "device init %d", rc);

    /* 1-3: the byte stream, in feeds of 1..16 bytes (or all at once) */
    FUZZ_CHECK(marv_slcan_rx_init(&rx) == MARV_OK, "rx init");
    chunk = (data[0] & 0x0Fu) + 1u;
    if (data[0] & 0x10u) {
        chunk = size;
    }
    while (off < size) {
        const size_t n = size - off < chunk ? size - off : chunk;
        size_t pos = 0u;
        while (pos < n) {
            size_t used = 12345u;
            const marv_slcan_rx before = rx;
            const int ev = marv_slcan_rx_feed(&rx, data + off + pos, n - pos, &used);
            FUZZ_CHECK(ev >= MARV_SLCAN_RX_NONE && ev <= MARV_SLCAN_RX_OVERLONG, "rx event %d", ev);
            FUZZ_CHECK(used <= n - pos, "rx used %u of %u", (unsigned)used, (unsigned)(n - pos));
            FUZZ_CHECK(ev == MARV_SLCAN_RX_NONE ? used == n - pos : used >= 1u,
                       "rx event %d used %u of %u", ev, (unsigned)used, (unsigned)(n - pos));
            FUZZ_CHECK(rx.len < MARV_SLCAN_LINE_MAX, "rx len %u", (unsigned)rx.len);
            FUZZ_CHECK(rx.lines >= before.lines && rx.overlong >= before.overlong &&
                           rx.bels >= before.bels && rx.garbage_bytes >= before.garbage_bytes,
                       "rx counters went down");
            FUZZ_CHECK((ev == MARV_SLCAN_RX_LINE) == (rx.lines == before.lines + 1u),
                       "rx event %d, lines %u -> %u", ev, before.lines, rx.lines);
            FUZZ_CHECK((ev == MARV_SLCAN_RX_BEL) == (rx.bels == before.bels + 1u),
                       "rx event %d, BELs %u -> %u", ev, before.bels, rx.bels);
            if (ev != MARV_SLCAN_RX_NONE) {
                log_event(g_ev_a, &n_events, ev, off + pos + used - 1u, &rx);
            }
            if (ev == MARV_SLCAN_RX_LINE) {
                size_t i;
                const uint8_t last = data[off + pos + used - 1u];
                FUZZ_CHECK(last == '\r' || last == '\n', "a line ended by 0x%02X",
                           (unsigned)last);
                FUZZ_CHECK(rx.line[rx.len] == '\0', "line not NUL-terminated");
                for (i = 0u; i < rx.len; ++i) {
                    FUZZ_CHECK(rx.line[i] != '\r' && rx.line[i] != '\n' && rx.line[i] != '\a',
                               "terminator inside a line at %u", (unsigned)i);
                }
                host_line(rx.line, rx.len);
                device_line(&dev, rx.line, rx.len, now_ms);
                now_ms += 7u;
            } else if (ev == MARV_SLCAN_RX_BEL) {
                FUZZ_CHECK(data[off + pos + used - 1u] == '\a', "BEL event for 0x%02X",
                           (unsigned)data[off + pos + used - 1u]);
            }
            pos += used;
        }
        off += n;
    }

    rx_bytewise(data, size, &rx, n_events);

    /* 4: the whole input as one line, and as a frame to format */
    host_line((const char *)data, size);
    device_line(&dev, (const char *)data, size, now_ms);
    format_frame(data, size);
    return 0;
}
