/* SLCAN (Lawicel ASCII): frame lines, line receiver, device side. See marv/marv_slcan.h. */
#include "marv/marv_slcan.h"

#include <string.h>

#define BEL_CHAR '\a'
#define LAWICEL_TS_MODULO 60000u /* Lawicel time stamps count milliseconds 0..59999 */

static const char HEX_DIGITS[] = "0123456789ABCDEF";

static int hexval(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    return -1;
}

/* n (<= 8) hex digits at s -> *v; 0 if one is not a hex digit (then *v is untouched). */
static int hexn(const char *s, size_t n, uint32_t *v)
{
    uint32_t x = 0u;
    size_t i;
    for (i = 0u; i < n; ++i) {
        const int h = hexval(s[i]);
        if (h < 0) {
            return 0;
        }
        x = (x << 4) | (uint32_t)h;
    }
    *v = x;
    return 1;
}

static int is_frame_start(char c) { return c == 't' || c == 'T' || c == 'r' || c == 'R'; }

/* ---------------------------------------------------------------- frames */
static size_t format_impl(const marv_can_frame *f, uint32_t flags, int with_ts, uint32_t ts,
                          char *buf, size_t n)
{
    /* the frame's first character by (RTR, extended): t T r R */
    static const char FRAME_KIND[4] = {'t', 'T', 'r', 'R'};
    size_t k = 0u;
    size_t i;
    size_t need;
    int ext;
    int rtr;
    unsigned idlen;
    if (f == NULL || buf == NULL || f->len > 8u || f->id > 0x1FFFFFFFu ||
        (with_ts && ts > 0xFFFFu)) {
        return 0u;
    }
    /* cppcheck-suppress misra-c2012-10.3 ; the value of a C99 comparison (int 0 or 1) stored unchanged in an int flag: marv keeps its flags as int 0/1 throughout its interfaces, not bool */
    ext = (flags & MARV_SLCAN_F_EXT) != 0u || f->id > 0x7FFu;
    /* cppcheck-suppress misra-c2012-10.3 ; the value of a C99 comparison (int 0 or 1) stored unchanged in an int flag: marv keeps its flags as int 0/1 throughout its interfaces, not bool */
    rtr = (flags & MARV_SLCAN_F_RTR) != 0u;
    idlen = ext ? 8u : 3u;
    /* cppcheck-suppress misra-c2012-10.7 ; every term is small and non-negative (idlen 3 or 8, f->len <= 8, checked above): the unsigned int terms widen to size_t exactly */
    need = 1u + idlen + 1u + (rtr ? 0u : 2u * (size_t)f->len) + (with_ts ? 4u : 0u) + 2u;
    if (n < need) {
        return 0u;
    }
    buf[k] = FRAME_KIND[(rtr ? 2u : 0u) + (ext ? 1u : 0u)];
    k++;
    for (i = idlen; i > 0u; --i) {
        buf[k] = HEX_DIGITS[(f->id >> (4u * (i - 1u))) & 0xFu];
        k++;
    }
    /* cppcheck-suppress misra-c2012-10.2 ; '0' + f->len (f->len <= 8, checked above) is the DLC digit: a character plus an unsigned integer, which rule 10.2 permits; the addon flags the unsigned operand */
    buf[k] = (char)('0' + f->len);
    k++;
    if (!rtr) {
        for (i = 0u; i < f->len; ++i) {
            buf[k] = HEX_DIGITS[(f->data[i] >> 4) & 0xFu];
            k++;
            buf[k] = HEX_DIGITS[f->data[i] & 0xFu];
            k++;
        }
    }
    if (with_ts != 0) {
        for (i = 4u; i > 0u; --i) {
            buf[k] = HEX_DIGITS[(ts >> (4u * (i - 1u))) & 0xFu];
            k++;
        }
    }
    buf[k] = '\r';
    k++;
    buf[k] = '\0';
    return k;
}

size_t marv_slcan_format(const marv_can_frame *f, uint32_t flags, char *buf, size_t n)
{
    return format_impl(f, flags, 0, 0u, buf, n);
}

size_t marv_slcan_format_ts(const marv_can_frame *f, uint32_t flags, uint32_t ts, char *buf,
                            size_t n)
{
    return format_impl(f, flags, 1, ts, buf, n);
}

int marv_slcan_decode(const char *line, size_t len, marv_can_frame *f, uint32_t *flags,
                      int32_t *timestamp)
{
    size_t idlen;
    size_t base;
    uint32_t id;
    uint32_t v;
    uint32_t ts = 0u;
    int rtr;
    int ext;
    int has_ts;
    size_t dlc;
    marv_can_frame out;
    if (line == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    if (len < 1u) {
        return MARV_SLCAN_E_LENGTH;
    }
    switch (line[0]) {
    case 't':
        ext = 0;
        rtr = 0;
        break;
    case 'T':
        ext = 1;
        rtr = 0;
        break;
    case 'r':
        ext = 0;
        rtr = 1;
        break;
    case 'R':
        ext = 1;
        rtr = 1;
        break;
    default:
        return MARV_SLCAN_E_TYPE;
    }
    /* cppcheck-suppress misra-c2012-10.6 ; the operands are the unsigned constants 8 and 3: the size_t gets exactly 8 or 3 */
    idlen = ext ? 8u : 3u;
    if (len < 1u + idlen + 1u) {
        return MARV_SLCAN_E_LENGTH;
    }
    if (!hexn(&line[1], idlen, &id)) {
        return MARV_SLCAN_E_HEX;
    }
    if ((!ext && id > 0x7FFu) || (ext && id > 0x1FFFFFFFu)) {
        return MARV_SLCAN_E_ID;
    }
    if (line[1u + idlen] < '0' || line[1u + idlen] > '8') {
        return MARV_SLCAN_E_DLC;
    }
    /* cppcheck-suppress misra-c2012-10.8 ; line[1u + idlen] is '0'..'8' (checked just above): the difference is 0..8 and converts to size_t exactly */
    dlc = (size_t)(line[1u + idlen] - '0');
    base = 1u + idlen + 1u + (rtr ? 0u : 2u * dlc);
    if (len != base && len != base + 4u) {
        return MARV_SLCAN_E_LENGTH;
    }
    /* cppcheck-suppress misra-c2012-10.3 ; the value of a C99 comparison (int 0 or 1) stored unchanged in an int flag: marv keeps its flags as int 0/1 throughout its interfaces, not bool */
    has_ts = len == base + 4u;
    if (has_ts && !hexn(&line[base], 4u, &ts)) {
        return MARV_SLCAN_E_HEX;
    }
    (void)memset(&out, 0, sizeof out);
    out.id = id;
    out.len = (uint8_t)dlc;
    if (!rtr) {
        size_t i;
        for (i = 0u; i < dlc; ++i) {
            if (!hexn(&line[2u + idlen + 2u * i], 2u, &v)) {
                return MARV_SLCAN_E_HEX;
            }
            out.data[i] = (uint8_t)v;
        }
    }
    *f = out;
    if (flags != NULL) {
        *flags = (ext ? MARV_SLCAN_F_EXT : 0u) | (rtr ? MARV_SLCAN_F_RTR : 0u);
    }
    if (timestamp != NULL) {
        *timestamp = has_ts ? (int32_t)ts : -1;
    }
    return MARV_OK;
}

int marv_slcan_parse(const char *line, size_t len, marv_can_frame *f, uint32_t *flags)
{
    return marv_slcan_decode(line, len, f, flags, NULL) == MARV_OK ? 1 : 0;
}

int marv_slcan_scan(const char *line, size_t len, marv_can_frame *f, uint32_t *flags,
                    size_t *skipped)
{
    size_t off;
    int first;
    if (line == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    first = marv_slcan_decode(line, len, f, flags, NULL);
    if (first == MARV_OK) {
        if (skipped != NULL) {
            *skipped = 0u;
        }
        return MARV_OK;
    }
    for (off = 1u; off < len; ++off) {
        if (is_frame_start(line[off]) &&
            marv_slcan_decode(&line[off], len - off, f, flags, NULL) == MARV_OK) {
            if (skipped != NULL) {
                *skipped = off;
            }
            return MARV_OK;
        }
    }
    return first;
}

static const uint32_t LAWICEL_RATES[9] = {10000u,  20000u,  50000u,  100000u, 125000u,
                                          250000u, 500000u, 800000u, 1000000u};

int marv_slcan_bitrate_code(uint32_t bitrate)
{
    int i;
    for (i = 0; i < 9; ++i) {
        if (LAWICEL_RATES[i] == bitrate) {
            return i;
        }
    }
    return -1;
}

uint32_t marv_slcan_bitrate_of_code(int code)
{
    return (code >= 0 && code <= 8) ? LAWICEL_RATES[code] : 0u;
}

/* ---------------------------------------------------------------- line receiver */
int marv_slcan_rx_init(marv_slcan_rx *rx)
{
    if (rx == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(rx, 0, sizeof *rx);
    return MARV_OK;
}

/* The buffer is full and another character comes: keep the part from the last frame-start
 * letter (not the first character) on, or drop it all and discard up to the terminator. */
static void overflow(marv_slcan_rx *rx)
{
    size_t k = rx->len;
    rx->overlong++;
    while (k > 1u && !is_frame_start(rx->line[k - 1u])) {
        --k;
    }
    if (k > 1u) {
        --k; /* index of that letter */
        rx->garbage_bytes += (uint32_t)k;
        (void)memmove(rx->line, &rx->line[k], rx->len - k);
        rx->len -= k;
    } else {
        rx->garbage_bytes += (uint32_t)rx->len;
        rx->len = 0u;
        rx->discarding = 1;
    }
}

int marv_slcan_rx_feed(marv_slcan_rx *rx, const uint8_t *data, size_t n, size_t *used)
{
    size_t i;
    if (rx == NULL || used == NULL || (data == NULL && n > 0u)) {
        return MARV_E_NULL;
    }
    *used = 0u;
    if (rx->complete != 0) { /* the line reported last time is done with */
        rx->complete = 0;
        rx->len = 0u;
        rx->line[0] = '\0';
    }
    for (i = 0u; i < n; ++i) {
        const char c = (char)data[i];
        if (c == '\r' || c == '\n') {
            if (rx->discarding != 0) {
                rx->discarding = 0;
                rx->len = 0u;
                *used = i + 1u;
                return MARV_SLCAN_RX_OVERLONG;
            }
            if (rx->len == 0u && c == '\n') {
                continue; /* the '\n' of "\r\n", or a blank '\n' line */
            }
            rx->line[rx->len] = '\0';
            rx->complete = 1;
            rx->lines++;
            *used = i + 1u;
            return MARV_SLCAN_RX_LINE;
        }
        if (c == BEL_CHAR) {
            rx->bels++;
            rx->garbage_bytes += (uint32_t)rx->len;
            rx->len = 0u;
            rx->discarding = 0;
            *used = i + 1u;
            return MARV_SLCAN_RX_BEL;
        }
        if (rx->discarding != 0) {
            if (!is_frame_start(c)) {
                rx->garbage_bytes++;
                continue;
            }
            rx->discarding = 0; /* resynchronise on a frame start */
        }
        if (rx->len >= MARV_SLCAN_LINE_MAX - 1u) {
            overflow(rx);
            if (rx->discarding != 0) {
                if (!is_frame_start(c)) {
                    rx->garbage_bytes++; /* belongs to the discarded line too */
                    continue;
                }
                rx->discarding = 0; /* a frame start: the new line begins with it */
            }
        }
        rx->line[rx->len] = c;
        rx->len++;
    }
    *used = n;
    return MARV_SLCAN_RX_NONE;
}

/* ---------------------------------------------------------------- device side */
static int serial_ok(const char *s)
{
    size_t i;
    for (i = 0u; i < 4u; ++i) {
        const char c = s[i];
        if (!((c >= '0' && c <= '9') || (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'))) {
            return 0;
        }
    }
    return s[4] == '\0';
}

int marv_slcan_device_default_config(marv_slcan_device_config *cfg)
{
    if (cfg == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(cfg, 0, sizeof *cfg);
    cfg->hw_version = 0x10u;
    cfg->sw_version = 0x13u;
    (void)memcpy(cfg->serial, "MARV", 5u);
    cfg->bitrate_code = -1;
    cfg->options = 0u;
    return MARV_OK;
}

int marv_slcan_device_init(marv_slcan_device *d, const marv_slcan_device_config *cfg)
{
    const marv_slcan_device_config *conf = cfg;
    marv_slcan_device_config def;
    if (d == NULL) {
        return MARV_E_NULL;
    }
    if (conf == NULL) {
        (void)marv_slcan_device_default_config(&def);
        conf = &def;
    }
    if (!serial_ok(conf->serial)) {
        return MARV_SLCAN_E_SERIAL;
    }
    if (conf->bitrate_code < -1 || conf->bitrate_code > 8) {
        return MARV_SLCAN_E_BITRATE;
    }
    if ((conf->options & ~(MARV_SLCAN_DEV_ACK_FRAMES | MARV_SLCAN_DEV_START_OPEN)) != 0u) {
        return MARV_SLCAN_E_OPTIONS;
    }
    if ((conf->options & MARV_SLCAN_DEV_START_OPEN) != 0u && conf->bitrate_code < 0) {
        return MARV_SLCAN_E_BITRATE;
    }
    (void)memset(d, 0, sizeof *d);
    d->cfg = *conf;
    d->bitrate_code = conf->bitrate_code;
    d->acceptance_mask = 0xFFFFFFFFu;
    /* cppcheck-suppress misra-c2012-10.6 ; the operands are the int constants MARV_SLCAN_OPEN / MARV_SLCAN_CLOSED (cppcheck types them signed char); the int state gets one of them exactly */
    d->state = (conf->options & MARV_SLCAN_DEV_START_OPEN) != 0u ? MARV_SLCAN_OPEN
                                                                 : MARV_SLCAN_CLOSED;
    return MARV_OK;
}

static void set_reply(marv_slcan_event *ev, const char *s)
{
    size_t k = strlen(s);
    if (k >= MARV_SLCAN_REPLY_MAX) {
        k = MARV_SLCAN_REPLY_MAX - 1u; /* not reached: every answer here is shorter */
    }
    (void)memcpy(ev->reply, s, k);
    ev->reply[k] = '\0';
    ev->reply_len = k;
}

/* "<letter>" followed by two bytes as 4 hex digits and '\r'. */
static void reply_hex4(marv_slcan_event *ev, char letter, uint8_t a, uint8_t b)
{
    ev->reply[0] = letter;
    ev->reply[1] = HEX_DIGITS[(a >> 4) & 0xFu];
    ev->reply[2] = HEX_DIGITS[a & 0xFu];
    ev->reply[3] = HEX_DIGITS[(b >> 4) & 0xFu];
    ev->reply[4] = HEX_DIGITS[b & 0xFu];
    ev->reply[5] = '\r';
    ev->reply[6] = '\0';
    ev->reply_len = 6u;
}

static void refuse(marv_slcan_device *d, marv_slcan_event *ev, int code)
{
    ev->kind = MARV_SLCAN_EV_ERROR;
    ev->error = code;
    set_reply(ev, "\a");
    d->errors++;
}

static void ok(marv_slcan_device *d, marv_slcan_event *ev)
{
    ev->kind = MARV_SLCAN_EV_COMMAND;
    ev->error = MARV_OK;
    set_reply(ev, "\r");
    d->commands++;
}

/* A command that only works on a closed channel and takes `digits` hex digits. 1 = syntax ok
 * and allowed (*v holds the argument); otherwise the event is already the refusal. */
static int closed_cmd_arg(marv_slcan_device *d, const char *l, size_t n, size_t digits,
                          uint32_t *v, marv_slcan_event *ev)
{
    if (n != 1u + digits || !hexn(&l[1], digits, v)) {
        refuse(d, ev, MARV_SLCAN_E_COMMAND);
        return 0;
    }
    if (d->state != MARV_SLCAN_CLOSED) {
        refuse(d, ev, MARV_SLCAN_E_STATE);
        return 0;
    }
    return 1;
}

static void command(marv_slcan_device *d, const char *l, size_t n, marv_slcan_event *ev)
{
    uint32_t v = 0u;
    switch (l[0]) {
    case 'S':
        if (closed_cmd_arg(d, l, n, 1u, &v, ev) != 0) {
            if (v > 8u) {
                refuse(d, ev, MARV_SLCAN_E_COMMAND);
            } else {
                d->bitrate_code = (int)v;
                ok(d, ev);
            }
        }
        break;
    case 's':
        if (closed_cmd_arg(d, l, n, 4u, &v, ev) != 0) {
            d->btr0 = (uint8_t)(v >> 8);
            d->btr1 = (uint8_t)(v & 0xFFu);
            d->bitrate_code = MARV_SLCAN_BITRATE_BTR;
            ok(d, ev);
        }
        break;
    case 'O':
    case 'L':
        if (n != 1u) {
            refuse(d, ev, MARV_SLCAN_E_COMMAND);
        } else if (d->state != MARV_SLCAN_CLOSED || d->bitrate_code < 0) {
            refuse(d, ev, MARV_SLCAN_E_STATE);
        } else {
            /* cppcheck-suppress misra-c2012-10.6 ; the operands are the int constants MARV_SLCAN_OPEN / MARV_SLCAN_LISTEN (cppcheck types them signed char); the int state gets one of them exactly */
            d->state = l[0] == 'O' ? MARV_SLCAN_OPEN : MARV_SLCAN_LISTEN;
            ok(d, ev);
        }
        break;
    case 'C':
        if (n != 1u) {
            refuse(d, ev, MARV_SLCAN_E_COMMAND);
        } else {
            d->state = MARV_SLCAN_CLOSED;
            ok(d, ev);
        }
        break;
    case 'V':
    case 'v':
        if (n != 1u) {
            refuse(d, ev, MARV_SLCAN_E_COMMAND);
        } else {
            ok(d, ev);
            reply_hex4(ev, l[0], d->cfg.hw_version, d->cfg.sw_version);
        }
        break;
    case 'N':
        if (n != 1u) {
            refuse(d, ev, MARV_SLCAN_E_COMMAND);
        } else {
            ok(d, ev);
            ev->reply[0] = 'N';
            (void)memcpy(&ev->reply[1], d->cfg.serial, 4u);
            ev->reply[5] = '\r';
            ev->reply[6] = '\0';
            ev->reply_len = 6u;
        }
        break;
    case 'F':
        if (n != 1u) {
            refuse(d, ev, MARV_SLCAN_E_COMMAND);
        } else {
            ok(d, ev);
            ev->reply[0] = 'F';
            ev->reply[1] = HEX_DIGITS[(d->status >> 4) & 0xFu];
            ev->reply[2] = HEX_DIGITS[d->status & 0xFu];
            ev->reply[3] = '\r';
            ev->reply[4] = '\0';
            ev->reply_len = 4u;
            d->status = 0u;
        }
        break;
    case 'Z':
        if (closed_cmd_arg(d, l, n, 1u, &v, ev) != 0) {
            if (v > 1u) {
                refuse(d, ev, MARV_SLCAN_E_COMMAND);
            } else {
                d->timestamps = (int)v;
                ok(d, ev);
            }
        }
        break;
    case 'X':
        if (closed_cmd_arg(d, l, n, 1u, &v, ev) != 0) {
            if (v == 1u) {
                ok(d, ev);
            } else if (v == 0u) {
                refuse(d, ev, MARV_SLCAN_E_UNSUPPORTED); /* polling mode (P, A) */
            } else {
                refuse(d, ev, MARV_SLCAN_E_COMMAND);
            }
        }
        break;
    case 'W':
        if (closed_cmd_arg(d, l, n, 1u, &v, ev) != 0) {
            d->filter_mode = (uint8_t)v;
            ok(d, ev);
        }
        break;
    case 'M':
        if (closed_cmd_arg(d, l, n, 8u, &v, ev) != 0) {
            d->acceptance_code = v;
            ok(d, ev);
        }
        break;
    case 'm':
        if (closed_cmd_arg(d, l, n, 8u, &v, ev) != 0) {
            d->acceptance_mask = v;
            ok(d, ev);
        }
        break;
    case 'P':
    case 'A':
    case 'U':
    case 'Q':
        refuse(d, ev, MARV_SLCAN_E_UNSUPPORTED);
        break;
    default:
        refuse(d, ev, MARV_SLCAN_E_COMMAND);
        break;
    }
}

int marv_slcan_device_handle(marv_slcan_device *d, const char *line, size_t len,
                             marv_slcan_event *ev)
{
    marv_can_frame f;
    uint32_t flags = 0u;
    size_t skipped = 0u;
    int rc;
    if (d == NULL || ev == NULL || (line == NULL && len > 0u)) {
        return MARV_E_NULL;
    }
    (void)memset(ev, 0, sizeof *ev);
    if (len == 0u) {
        ev->kind = MARV_SLCAN_EV_NONE;
        return MARV_OK;
    }
    ev->command = line[0];
    rc = marv_slcan_scan(line, len, &f, &flags, &skipped);
    if (rc == MARV_OK) {
        if (d->state == MARV_SLCAN_CLOSED) {
            refuse(d, ev, MARV_SLCAN_E_CLOSED);
        } else if (d->state == MARV_SLCAN_LISTEN) {
            refuse(d, ev, MARV_SLCAN_E_LISTEN_ONLY);
        } else {
            ev->kind = MARV_SLCAN_EV_FRAME;
            ev->frame = f;
            ev->flags = flags;
            ev->skipped = skipped;
            if ((d->cfg.options & MARV_SLCAN_DEV_ACK_FRAMES) != 0u) {
                set_reply(ev, (flags & MARV_SLCAN_F_EXT) != 0u ? "Z\r" : "z\r");
            }
            d->frames++;
        }
        return MARV_OK;
    }
    if (is_frame_start(line[0]) != 0) {
        refuse(d, ev, rc); /* a broken frame line: why it is broken */
        return MARV_OK;
    }
    command(d, line, len, ev);
    return MARV_OK;
}

int marv_slcan_device_format(const marv_slcan_device *d, const marv_can_frame *f,
                             uint32_t flags, uint32_t now_ms, char *buf, size_t n,
                             size_t *out_len)
{
    size_t k;
    if (d == NULL || f == NULL || buf == NULL || out_len == NULL) {
        return MARV_E_NULL;
    }
    *out_len = 0u;
    if (d->state == MARV_SLCAN_CLOSED) {
        return MARV_SLCAN_E_CLOSED;
    }
    if (f->len > 8u || f->id > 0x1FFFFFFFu) {
        return MARV_SLCAN_E_FRAME;
    }
    k = d->timestamps ? marv_slcan_format_ts(f, flags, now_ms % LAWICEL_TS_MODULO, buf, n)
                      : marv_slcan_format(f, flags, buf, n);
    if (k == 0u) {
        return MARV_SLCAN_E_BUFFER;
    }
    *out_len = k;
    return MARV_OK;
}

int marv_slcan_device_set_status(marv_slcan_device *d, uint8_t bits)
{
    if (d == NULL) {
        return MARV_E_NULL;
    }
    d->status = (uint8_t)(d->status | bits);
    return MARV_OK;
}
