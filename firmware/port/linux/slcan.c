/* SLCAN (Lawicel ASCII) back-end of the Linux CAN transport. See marv_linux/can_transport.h. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include "can_internal.h"

#define BEL 0x07

/* ---------------------------------------------------------------- formatting and parsing */
static const char HEX[] = "0123456789ABCDEF";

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

/* n hex digits at s -> *v; 0 if one is not a hex digit. */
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

size_t marv_slcan_format(const marv_can_frame *f, uint32_t flags, char *buf, size_t n)
{
    size_t k = 0u, i;
    const int ext = (flags & MARV_CAN_F_EXT) != 0u || (f != NULL && f->id > 0x7FFu);
    const int rtr = (flags & MARV_CAN_F_RTR) != 0u;
    const unsigned idlen = ext ? 8u : 3u;
    if (f == NULL || buf == NULL || f->len > 8u || f->id > 0x1FFFFFFFu) {
        return 0u;
    }
    if (n < 1u + idlen + 1u + (rtr ? 0u : 2u * f->len) + 2u) {
        return 0u;
    }
    buf[k++] = rtr ? (ext ? 'R' : 'r') : (ext ? 'T' : 't');
    for (i = idlen; i > 0u; --i) {
        buf[k++] = HEX[(f->id >> (4u * (i - 1u))) & 0xFu];
    }
    buf[k++] = (char)('0' + f->len);
    if (!rtr) {
        for (i = 0u; i < f->len; ++i) {
            buf[k++] = HEX[f->data[i] >> 4];
            buf[k++] = HEX[f->data[i] & 0xFu];
        }
    }
    buf[k++] = '\r';
    buf[k] = '\0';
    return k;
}

int marv_slcan_parse(const char *line, size_t len, marv_can_frame *f, uint32_t *flags)
{
    size_t idlen, base, i;
    uint32_t id, v;
    int rtr, ext, dlc;
    if (line == NULL || f == NULL || len < 1u) {
        return 0;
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
        return 0;
    }
    idlen = ext ? 8u : 3u;
    if (len < 1u + idlen + 1u) {
        return 0;
    }
    if (!hexn(line + 1, idlen, &id) || (!ext && id > 0x7FFu) || (ext && id > 0x1FFFFFFFu)) {
        return 0;
    }
    if (line[1 + idlen] < '0' || line[1 + idlen] > '8') {
        return 0;
    }
    dlc = line[1 + idlen] - '0';
    base = 1u + idlen + 1u + (rtr ? 0u : 2u * (size_t)dlc);
    if (len != base && len != base + 4u) {
        return 0;
    }
    if (len == base + 4u && !hexn(line + base, 4u, &v)) { /* time stamp suffix, ignored */
        return 0;
    }
    memset(f, 0, sizeof *f);
    f->id = id;
    f->len = (uint8_t)dlc;
    if (!rtr) {
        for (i = 0u; i < (size_t)dlc; ++i) {
            if (!hexn(line + 2u + idlen + 2u * i, 2u, &v)) {
                return 0;
            }
            f->data[i] = (uint8_t)v;
        }
    }
    if (flags != NULL) {
        *flags = (ext ? MARV_CAN_F_EXT : 0u) | (rtr ? MARV_CAN_F_RTR : 0u);
    }
    return 1;
}

int marv_slcan_bitrate_code(uint32_t bitrate)
{
    static const uint32_t RATES[] = {10000u,  20000u,  50000u,  100000u, 125000u,
                                     250000u, 500000u, 800000u, 1000000u};
    int i;
    for (i = 0; i < 9; ++i) {
        if (RATES[i] == bitrate) {
            return i;
        }
    }
    return -1;
}

/* ---------------------------------------------------------------- I/O helpers */
static int write_all(marv_can_transport *t, const char *buf, size_t len, int64_t deadline)
{
    size_t off = 0u;
    while (off < len) {
        const ssize_t n = write(t->fd, buf + off, len - off);
        if (n > 0) {
            off += (size_t)n;
            if (off < len) {
                t->stats.tx_retries++; /* partial write */
            }
            continue;
        }
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            struct pollfd p;
            const int64_t left = deadline - marv_can_mono_ms();
            if (left <= 0) {
                return marv_can_fail(t, MARV_CAN_E_TIMEOUT,
                                     "%s: serial write stalled for %d ms (%zu of %zu bytes "
                                     "written)",
                                     t->name, t->send_timeout_ms, off, len);
            }
            t->stats.tx_retries++;
            p.fd = t->fd;
            p.events = POLLOUT;
            p.revents = 0;
            if (poll(&p, 1, (int)left) < 0 && errno != EINTR) {
                return marv_can_fail(t, MARV_CAN_E_IO, "poll on %s: %s", t->name,
                                     strerror(errno));
            }
            continue;
        }
        if (n < 0 && (errno == EIO || errno == EPIPE)) {
            return marv_can_fail(t, MARV_CAN_E_CLOSED, "%s: serial line hung up (%s)", t->name,
                                 strerror(errno));
        }
        return marv_can_fail(t, MARV_CAN_E_IO, "write on %s: %s", t->name,
                             n < 0 ? strerror(errno) : "wrote nothing");
    }
    return 0;
}

static int reply(marv_can_transport *t, const char *s)
{
    return write_all(t, s, strlen(s), marv_can_mono_ms() + t->send_timeout_ms);
}

static speed_t baud_constant(uint32_t baud)
{
    switch (baud) {
    case 9600u:
        return B9600;
    case 19200u:
        return B19200;
    case 38400u:
        return B38400;
    case 57600u:
        return B57600;
    case 115200u:
        return B115200;
    case 230400u:
        return B230400;
    case 460800u:
        return B460800;
    case 500000u:
        return B500000;
    case 921600u:
        return B921600;
    case 1000000u:
        return B1000000;
    case 2000000u:
        return B2000000;
    case 3000000u:
        return B3000000;
    default:
        return B0;
    }
}

/* ---------------------------------------------------------------- open / close */
int marv_can_open_slcan_fd(marv_can_transport *t, int fd, const char *name,
                           const marv_can_options *o)
{
    int rc, fl;
    marv_can_options def;
    if (t == NULL) {
        return MARV_CAN_E_PARAM;
    }
    memset(t, 0, sizeof *t);
    t->fd = -1;
    if (o == NULL) {
        marv_can_default_options(&def);
        o = &def;
    }
    snprintf(t->name, sizeof t->name, "%s", name ? name : "slcan");
    if (fd < 0) {
        return marv_can_fail(t, MARV_CAN_E_PARAM, "slcan: invalid descriptor");
    }
    rc = marv_can_apply_options(t, o);
    if (rc != 0) {
        close(fd);
        return rc;
    }
    fl = fcntl(fd, F_GETFL);
    if (fl < 0 || fcntl(fd, F_SETFL, fl | O_NONBLOCK) < 0) {
        const int err = errno;
        close(fd);
        return marv_can_fail(t, MARV_CAN_E_IO, "fcntl(O_NONBLOCK) on %s: %s", t->name,
                             strerror(err));
    }
    (void)fcntl(fd, F_SETFD, FD_CLOEXEC);
    if (isatty(fd)) {
        struct termios tio;
        const speed_t sp = baud_constant(o->baud ? o->baud : 115200u);
        if (sp == B0) {
            close(fd);
            return marv_can_fail(t, MARV_CAN_E_PARAM, "%s: unsupported baud rate %u", t->name,
                                 (unsigned)o->baud);
        }
        if (tcgetattr(fd, &t->saved_termios) == 0) {
            t->have_termios = 1;
        }
        memset(&tio, 0, sizeof tio);
        if (tcgetattr(fd, &tio) < 0) {
            const int err = errno;
            close(fd);
            return marv_can_fail(t, MARV_CAN_E_IO, "tcgetattr on %s: %s", t->name,
                                 strerror(err));
        }
        cfmakeraw(&tio);
        tio.c_cflag |= (tcflag_t)(CLOCAL | CREAD);
        tio.c_cflag &= (tcflag_t)~CRTSCTS;
        tio.c_cc[VMIN] = 1; /* with O_NONBLOCK: EAGAIN when empty, 0 = hang-up */
        tio.c_cc[VTIME] = 0;
        cfsetispeed(&tio, sp);
        cfsetospeed(&tio, sp);
        if (tcsetattr(fd, TCSANOW, &tio) < 0) {
            const int err = errno;
            close(fd);
            return marv_can_fail(t, MARV_CAN_E_IO, "tcsetattr (raw mode) on %s: %s", t->name,
                                 strerror(err));
        }
    }
    t->fd = fd;
    t->kind = MARV_CAN_SLCAN;
    if (o->bitrate != 0u && !t->slcan_device) {
        char cmd[16];
        const int code = marv_slcan_bitrate_code(o->bitrate);
        if (code < 0) {
            marv_slcan_close(t);
            t->kind = MARV_CAN_NONE;
            return marv_can_fail(t, MARV_CAN_E_PARAM,
                                 "slcan: bit rate %u has no Lawicel code (10k, 20k, 50k, 100k, "
                                 "125k, 250k, 500k, 800k, 1M)",
                                 (unsigned)o->bitrate);
        }
        if (t->have_termios) {
            (void)tcflush(fd, TCIOFLUSH);
        }
        snprintf(cmd, sizeof cmd, "S%d\r", code);
        rc = reply(t, "C\r");
        if (rc == 0) {
            rc = reply(t, cmd);
        }
        if (rc == 0) {
            rc = reply(t, "O\r");
        }
        if (rc != 0) {
            char msg[256];
            snprintf(msg, sizeof msg, "%s", t->error);
            marv_slcan_close(t);
            t->kind = MARV_CAN_NONE;
            return marv_can_fail(t, rc, "slcan open commands: %s", msg);
        }
        t->slcan_close_on_exit = 1;
    }
    return 0;
}

int marv_can_open_slcan(marv_can_transport *t, const char *path, const marv_can_options *o)
{
    int fd;
    if (t == NULL) {
        return MARV_CAN_E_PARAM;
    }
    if (path == NULL || path[0] == '\0') {
        memset(t, 0, sizeof *t);
        t->fd = -1;
        return marv_can_fail(t, MARV_CAN_E_PARAM, "slcan: no serial device given");
    }
    fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        const int err = errno;
        memset(t, 0, sizeof *t);
        t->fd = -1;
        snprintf(t->name, sizeof t->name, "%s", path);
        if (err == ENOENT || err == ENXIO || err == ENODEV) {
            return marv_can_fail(t, MARV_CAN_E_NODEV, "no serial device %s (%s)", path,
                                 strerror(err));
        }
        if (err == EACCES || err == EPERM) {
            return marv_can_fail(t, MARV_CAN_E_PERM,
                                 "%s: permission denied (add yourself to group dialout?)", path);
        }
        return marv_can_fail(t, MARV_CAN_E_IO, "open %s: %s", path, strerror(err));
    }
    return marv_can_open_slcan_fd(t, fd, path, o);
}

void marv_slcan_close(marv_can_transport *t)
{
    if (t->fd >= 0) {
        if (t->slcan_close_on_exit) {
            (void)reply(t, "C\r");
        }
        if (t->have_termios) {
            (void)tcsetattr(t->fd, TCSANOW, &t->saved_termios);
        }
        close(t->fd);
    }
    t->fd = -1;
    t->have_termios = 0;
    t->slcan_close_on_exit = 0;
}

/* ---------------------------------------------------------------- send */
int marv_slcan_send(marv_can_transport *t, const marv_can_frame *f)
{
    char buf[32];
    const size_t n = marv_slcan_format(f, 0u, buf, sizeof buf);
    int rc;
    if (n == 0u) {
        return marv_can_fail(t, MARV_CAN_E_PARAM, "slcan: cannot format frame 0x%X",
                             (unsigned)f->id);
    }
    rc = write_all(t, buf, n, marv_can_mono_ms() + t->send_timeout_ms);
    if (rc == 0) {
        t->stats.tx_frames++;
    } else if (rc == MARV_CAN_E_TIMEOUT) {
        t->stats.tx_dropped++;
    }
    return rc;
}

/* ---------------------------------------------------------------- receive */
/* Device role: answer an adapter command line. 1 = it was a command. */
static int device_command(marv_can_transport *t, const char *l, size_t n)
{
    const char *ans = NULL;
    switch (l[0]) {
    case 'O':
    case 'C':
    case 'L':
        ans = (n == 1u) ? "\r" : NULL;
        break;
    case 'S':
        ans = (n == 2u && l[1] >= '0' && l[1] <= '8') ? "\r" : NULL;
        break;
    case 's':
    case 'Z':
    case 'X':
    case 'W':
    case 'M':
    case 'm':
    case 'U':
    case 'Q':
        ans = (n >= 2u) ? "\r" : NULL;
        break;
    case 'V':
        ans = (n == 1u) ? "V1013\r" : NULL;
        break;
    case 'v':
        ans = (n == 1u) ? "v1013\r" : NULL;
        break;
    case 'N':
        ans = (n == 1u) ? "NMARV\r" : NULL;
        break;
    case 'F':
        ans = (n == 1u) ? "F00\r" : NULL;
        break;
    default:
        break;
    }
    if (ans == NULL) {
        return 0;
    }
    t->stats.slcan_commands++;
    (void)reply(t, ans);
    return 1;
}

/* Host role: adapter status answer "Fxx" -> event. */
static int host_status(marv_can_transport *t, const char *l, size_t n, marv_can_msg *m)
{
    uint32_t v;
    static const char *const BITS[8] = {"rx-fifo-full", "tx-fifo-full", "error-warning",
                                        "data-overrun", "bit4",         "error-passive",
                                        "arbitration-lost", "bus-error"};
    size_t k;
    int i;
    if (n != 3u || l[0] != 'F' || !hexn(l + 1, 2u, &v)) {
        return 0;
    }
    memset(m, 0, sizeof *m);
    m->flags = MARV_CAN_F_ERR;
    m->t_us = t->rbuf_t_us;
    m->frame.len = 1u;
    m->frame.data[0] = (uint8_t)v;
    k = (size_t)snprintf(t->status, sizeof t->status, "%s: adapter status 0x%02X", t->name,
                         (unsigned)v);
    for (i = 0; i < 8 && k < sizeof t->status; ++i) {
        if (v & (1u << i)) {
            k += (size_t)snprintf(t->status + k, sizeof t->status - k, " %s", BITS[i]);
        }
    }
    t->stats.rx_error_frames++;
    return 1;
}

/* A complete line: 1 = frame in *m, 2 = event in *m, 0 = consumed. */
static int handle_line(marv_can_transport *t, marv_can_msg *m)
{
    const char *l = t->line;
    const size_t n = t->line_len;
    size_t off;
    uint32_t flags = 0u;
    marv_can_frame f;

    if (n == 0u) {
        return 0; /* bare '\r': an OK answer */
    }
    for (off = 0u; off < n; ++off) {
        if (off > 0u && !is_frame_start(l[off])) {
            continue;
        }
        if (marv_slcan_parse(l + off, n - off, &f, &flags)) {
            t->stats.rx_garbage_bytes += off;
            if (off > 0u) {
                t->stats.rx_malformed++;
            }
            if (!marv_can_id_wanted(t, f.id, flags)) {
                t->stats.rx_filtered++;
                return 0;
            }
            memset(m, 0, sizeof *m);
            m->frame = f;
            m->flags = flags;
            m->t_us = t->rbuf_t_us;
            t->stats.rx_frames++;
            return 1;
        }
        if (off == 0u) {
            /* not a frame: maybe a command (device) or an answer (host) */
            if (t->slcan_device) {
                if (device_command(t, l, n)) {
                    return 0;
                }
            } else {
                if ((n == 1u && (l[0] == 'z' || l[0] == 'Z')) ||
                    ((l[0] == 'V' || l[0] == 'v' || l[0] == 'N') && n == 5u)) {
                    return 0; /* transmit acknowledgement, version, serial number */
                }
                if (host_status(t, l, n, m)) {
                    return 2;
                }
            }
        }
    }
    t->stats.rx_malformed++;
    t->stats.rx_garbage_bytes += n;
    if (t->slcan_device) {
        (void)reply(t, "\a");
    }
    return 0;
}

/* Consume buffered bytes until a frame or event is complete. */
static int process(marv_can_transport *t, marv_can_msg *m)
{
    while (t->rpos < t->rlen) {
        const char c = (char)t->rbuf[t->rpos++];
        if (c == '\r' || c == '\n') {
            const int r = handle_line(t, m);
            t->line_len = 0u;
            if (r != 0) {
                return r;
            }
        } else if (c == BEL) {
            t->stats.slcan_nak++;
            t->stats.rx_garbage_bytes += t->line_len;
            t->line_len = 0u;
            snprintf(t->status, sizeof t->status,
                     "%s: adapter answered BEL (error: command refused or frame not sent)",
                     t->name);
            memset(m, 0, sizeof *m);
            m->flags = MARV_CAN_F_ERR;
            m->t_us = t->rbuf_t_us;
            return 2;
        } else {
            if (t->line_len >= sizeof t->line - 1u) {
                /* over-long: keep from the last frame start on, or nothing */
                size_t k = t->line_len;
                while (k > 1u && !is_frame_start(t->line[k - 1u])) {
                    --k;
                }
                if (k > 1u) {
                    --k;
                    t->stats.rx_garbage_bytes += k;
                    memmove(t->line, t->line + k, t->line_len - k);
                    t->line_len -= k;
                } else {
                    t->stats.rx_garbage_bytes += t->line_len;
                    t->line_len = 0u;
                }
                t->stats.rx_malformed++;
            }
            t->line[t->line_len++] = c;
        }
    }
    return 0;
}

int marv_slcan_recv(marv_can_transport *t, marv_can_msg *m, int64_t deadline_us)
{
    for (;;) {
        ssize_t n;
        int r = process(t, m);
        if (r != 0) {
            return r;
        }
        n = read(t->fd, t->rbuf, sizeof t->rbuf);
        if (n > 0) {
            t->rpos = 0u;
            t->rlen = (size_t)n;
            t->rbuf_t_us = marv_can_now_us();
            continue;
        }
        if (n == 0) {
            return marv_can_fail(t, MARV_CAN_E_CLOSED, "%s: end of file (peer closed the line)",
                                 t->name);
        }
        if (errno == EINTR) {
            return 0;
        }
        if (errno == EIO) {
            return marv_can_fail(t, MARV_CAN_E_CLOSED, "%s: serial line hung up (peer closed)",
                                 t->name);
        }
        if (errno != EAGAIN && errno != EWOULDBLOCK) {
            return marv_can_fail(t, MARV_CAN_E_IO, "read on %s: %s", t->name, strerror(errno));
        }
        {
            const int w = marv_can_wait_readable(t->fd, deadline_us);
            if (w < 0) {
                return marv_can_fail(t, MARV_CAN_E_IO, "poll on %s: %s", t->name,
                                     strerror(errno));
            }
            if (w == 0) {
                return 0;
            }
            /* readable or hung up: the next read() tells */
        }
    }
}

/* ---------------------------------------------------------------- pty pair */
int marv_slcan_openpty(int *master, int *slave, char *slave_path, size_t n, char *err,
                       size_t errlen)
{
    int mfd, sfd;
    char path[128];
    struct termios tio;
#define PTY_FAIL(what)                                                                           \
    do {                                                                                         \
        if (err != NULL && errlen > 0u) {                                                        \
            snprintf(err, errlen, "pty: %s: %s", what, strerror(errno));                         \
        }                                                                                        \
        return MARV_CAN_E_IO;                                                                    \
    } while (0)
    if (master == NULL || slave == NULL) {
        errno = EINVAL;
        PTY_FAIL("arguments");
    }
    mfd = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (mfd < 0) {
        PTY_FAIL("posix_openpt");
    }
    if (grantpt(mfd) < 0 || unlockpt(mfd) < 0 || ptsname_r(mfd, path, sizeof path) != 0) {
        const int e = errno;
        close(mfd);
        errno = e;
        PTY_FAIL("grantpt/unlockpt/ptsname");
    }
    sfd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (sfd < 0) {
        const int e = errno;
        close(mfd);
        errno = e;
        PTY_FAIL(path);
    }
    if (tcgetattr(sfd, &tio) == 0) {
        cfmakeraw(&tio);
        tio.c_cflag |= (tcflag_t)(CLOCAL | CREAD);
        tio.c_cc[VMIN] = 1; /* with O_NONBLOCK: EAGAIN when empty, 0 = hang-up */
        tio.c_cc[VTIME] = 0;
        (void)tcsetattr(sfd, TCSANOW, &tio);
    }
    {
        const int fl = fcntl(mfd, F_GETFL);
        if (fl >= 0) {
            (void)fcntl(mfd, F_SETFL, fl | O_NONBLOCK);
        }
    }
    if (slave_path != NULL && n > 0u) {
        snprintf(slave_path, n, "%s", path);
    }
    *master = mfd;
    *slave = sfd;
    return 0;
#undef PTY_FAIL
}
