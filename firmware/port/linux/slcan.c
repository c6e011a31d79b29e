/* SLCAN (Lawicel ASCII) back-end of the Linux CAN transport: the serial I/O. The dialect itself
 * (frame lines, line assembly, the adapter's answers) is the core's marv/marv_slcan.h.
 * See marv_linux/can_transport.h. */
#define _GNU_SOURCE
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include "can_internal.h"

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
    (void)snprintf(t->name, sizeof t->name, "%s", name ? name : "slcan");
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
    (void)marv_slcan_rx_init(&t->rx);
    t->rx_garbage_seen = 0u;
    t->rx_overlong_seen = 0u;
    {
        /* device role: answers "V1013", "NMARV"; closed until the host's O; S6 preset */
        marv_slcan_device_config dc;
        (void)marv_slcan_device_default_config(&dc);
        dc.bitrate_code = 6;
        (void)marv_slcan_device_init(&t->dev, &dc);
    }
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
        (void)snprintf(cmd, sizeof cmd, "S%d\r", code);
        rc = reply(t, "C\r");
        if (rc == 0) {
            rc = reply(t, cmd);
        }
        if (rc == 0) {
            rc = reply(t, "O\r");
        }
        if (rc != 0) {
            char msg[256];
            (void)snprintf(msg, sizeof msg, "%s", t->error);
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
        (void)snprintf(t->name, sizeof t->name, "%s", path);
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
    char buf[MARV_SLCAN_OUT_MAX];
    size_t n = 0u;
    int rc;
    if (t->slcan_device) {
        /* adapter role: frames go to the host only while it has the channel open */
        rc = marv_slcan_device_format(&t->dev, f, 0u, (uint32_t)marv_can_mono_ms(), buf,
                                      sizeof buf, &n);
        if (rc == MARV_SLCAN_E_CLOSED) {
            t->stats.tx_dropped++;
            return marv_can_fail(t, MARV_CAN_E_DOWN,
                                 "%s: slcan device: the host has not opened the channel "
                                 "(no O command yet, or C)",
                                 t->name);
        }
    } else {
        n = marv_slcan_format(f, 0u, buf, sizeof buf);
    }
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
/* Host role: adapter status answer "Fxx" -> event. */
static int host_status(marv_can_transport *t, const char *l, size_t n, marv_can_msg *m)
{
    static const char *const BITS[8] = {"rx-fifo-full", "tx-fifo-full", "error-warning",
                                        "data-overrun", "bit4",         "error-passive",
                                        "arbitration-lost", "bus-error"};
    char hex[3];
    unsigned long v;
    size_t k;
    int i;
    if (n != 3u || l[0] != 'F' || !isxdigit((unsigned char)l[1]) ||
        !isxdigit((unsigned char)l[2])) {
        return 0;
    }
    hex[0] = l[1];
    hex[1] = l[2];
    hex[2] = '\0';
    v = strtoul(hex, NULL, 16); /* two hex digits, checked above */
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

/* A frame for the caller, after the software filter: 1 = delivered in *m, 0 = filtered. */
static int deliver(marv_can_transport *t, const marv_can_frame *f, uint32_t flags,
                   marv_can_msg *m)
{
    if (!marv_can_id_wanted(t, f->id, flags)) {
        t->stats.rx_filtered++;
        return 0;
    }
    memset(m, 0, sizeof *m);
    m->frame = *f;
    m->flags = flags;
    m->t_us = t->rbuf_t_us;
    t->stats.rx_frames++;
    return 1;
}

static void count_skipped(marv_can_transport *t, size_t skipped)
{
    t->stats.rx_garbage_bytes += skipped;
    if (skipped > 0u) {
        t->stats.rx_malformed++;
    }
}

/* Device role: one line through the core's adapter; answer it. 1 = frame in *m, 0 = none. */
static int device_line(marv_can_transport *t, const char *l, size_t n, marv_can_msg *m)
{
    marv_slcan_event ev;
    if (marv_slcan_device_handle(&t->dev, l, n, &ev) != MARV_OK) {
        return 0;
    }
    if (ev.reply_len > 0u) {
        (void)reply(t, ev.reply);
    }
    switch (ev.kind) {
    case MARV_SLCAN_EV_FRAME:
        count_skipped(t, ev.skipped);
        return deliver(t, &ev.frame, ev.flags, m);
    case MARV_SLCAN_EV_COMMAND:
        t->stats.slcan_commands++;
        return 0;
    case MARV_SLCAN_EV_ERROR:
        t->stats.slcan_refused++;
        if (ev.error != MARV_SLCAN_E_CLOSED && ev.error != MARV_SLCAN_E_LISTEN_ONLY &&
            ev.error != MARV_SLCAN_E_STATE && ev.error != MARV_SLCAN_E_UNSUPPORTED) {
            t->stats.rx_malformed++; /* not a state question: the line itself is bad */
            t->stats.rx_garbage_bytes += n;
        }
        return 0;
    default:
        return 0; /* empty line */
    }
}

/* Host role: one line from the adapter. 1 = frame in *m, 2 = event in *m, 0 = consumed. */
static int host_line(marv_can_transport *t, const char *l, size_t n, marv_can_msg *m)
{
    marv_can_frame f;
    uint32_t flags = 0u;
    size_t skipped = 0u;
    if (n == 0u) {
        return 0; /* bare '\r': an OK answer */
    }
    if (marv_slcan_scan(l, n, &f, &flags, &skipped) == MARV_OK) {
        count_skipped(t, skipped);
        return deliver(t, &f, flags, m);
    }
    if ((n == 1u && (l[0] == 'z' || l[0] == 'Z')) ||
        ((l[0] == 'V' || l[0] == 'v' || l[0] == 'N') && n == 5u)) {
        return 0; /* transmit acknowledgement, version, serial number */
    }
    if (host_status(t, l, n, m)) {
        return 2;
    }
    t->stats.rx_malformed++;
    t->stats.rx_garbage_bytes += n;
    return 0;
}

/* What the line receiver dropped since the last look goes to the transport's counters: the
 * bytes, and every over-long line as a malformed one. */
static void sync_rx_counters(marv_can_transport *t)
{
    t->stats.rx_garbage_bytes += (uint32_t)(t->rx.garbage_bytes - t->rx_garbage_seen);
    t->rx_garbage_seen = t->rx.garbage_bytes;
    t->stats.rx_malformed += (uint32_t)(t->rx.overlong - t->rx_overlong_seen);
    t->rx_overlong_seen = t->rx.overlong;
}

/* Consume buffered bytes until a frame or event is complete. */
static int process(marv_can_transport *t, marv_can_msg *m)
{
    while (t->rpos < t->rlen) {
        size_t used = 0u;
        int r = 0;
        const int ev =
            marv_slcan_rx_feed(&t->rx, t->rbuf + t->rpos, t->rlen - t->rpos, &used);
        t->rpos += used;
        sync_rx_counters(t);
        switch (ev) {
        case MARV_SLCAN_RX_LINE:
            r = t->slcan_device ? device_line(t, t->rx.line, t->rx.len, m)
                                : host_line(t, t->rx.line, t->rx.len, m);
            if (r != 0) {
                return r;
            }
            break;
        case MARV_SLCAN_RX_BEL:
            t->stats.slcan_nak++;
            (void)snprintf(t->status, sizeof t->status,
                     "%s: adapter answered BEL (error: command refused or frame not sent)",
                     t->name);
            memset(m, 0, sizeof *m);
            m->flags = MARV_CAN_F_ERR;
            m->t_us = t->rbuf_t_us;
            return 2;
        case MARV_SLCAN_RX_OVERLONG: /* counted in sync_rx_counters */
            if (t->slcan_device) {
                t->stats.slcan_refused++;
                (void)reply(t, "\a");
            }
            break;
        default:
            break; /* MARV_SLCAN_RX_NONE: every byte consumed */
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
            (void)snprintf(err, errlen, "pty: %s: %s", what, strerror(errno));                         \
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
        (void)snprintf(slave_path, n, "%s", path);
    }
    *master = mfd;
    *slave = sfd;
    return 0;
#undef PTY_FAIL
}
