/* Linux CAN transport: common front end (options, dispatch, errors, clocks). */
#define _GNU_SOURCE
#include <errno.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "can_internal.h"

void marv_can_default_options(marv_can_options *o)
{
    if (o == NULL) {
        return;
    }
    memset(o, 0, sizeof *o);
    o->err_mask = MARV_CAN_ERR_MASK_DEFAULT;
    o->send_timeout_ms = 20;
    o->baud = 115200u;
}

int marv_can_fail(marv_can_transport *t, int code, const char *fmt, ...)
{
    if (t != NULL) {
        va_list ap;
        va_start(ap, fmt);
        /* ap is started on the line above; clang-analyzer 14 misses it (a false positive) */
        /* NOLINTNEXTLINE(clang-analyzer-valist.Uninitialized) */
        (void)vsnprintf(t->error, sizeof t->error, fmt, ap);
        va_end(ap);
    }
    return code;
}

int marv_can_apply_options(marv_can_transport *t, const marv_can_options *o)
{
    marv_can_options def;
    size_t i;
    if (o == NULL) {
        marv_can_default_options(&def);
        o = &def;
    }
    if (o->n_ids > MARV_CAN_MAX_IDS || (o->n_ids > 0u && o->ids == NULL)) {
        return marv_can_fail(t, MARV_CAN_E_PARAM, "receive filter: %zu identifiers (max %u)",
                             o->n_ids, MARV_CAN_MAX_IDS);
    }
    if (o->send_timeout_ms < 0) {
        return marv_can_fail(t, MARV_CAN_E_PARAM, "send_timeout_ms must be >= 0");
    }
    t->accept_all = o->accept_all != 0;
    t->send_timeout_ms = o->send_timeout_ms;
    t->slcan_device = o->slcan_device != 0;
    if (o->ids != NULL) {
        for (i = 0u; i < o->n_ids; ++i) {
            if (o->ids[i] > 0x7FFu) {
                return marv_can_fail(t, MARV_CAN_E_PARAM,
                                     "receive filter: 0x%X is not an 11-bit identifier",
                                     (unsigned)o->ids[i]);
            }
            t->ids[i] = o->ids[i];
        }
        t->n_ids = o->n_ids;
    } else {
        t->n_ids = 0u;
        for (i = 0u; i < marv_proto_frame_count() && i < MARV_CAN_MAX_IDS; ++i) {
            t->ids[t->n_ids++] = marv_proto_frame_info_at(i)->id;
        }
    }
    return 0;
}

int marv_can_id_wanted(const marv_can_transport *t, uint32_t id, uint32_t flags)
{
    size_t i;
    if (t->accept_all) {
        return 1;
    }
    if ((flags & (MARV_CAN_F_EXT | MARV_CAN_F_RTR)) != 0u) {
        return 0;
    }
    for (i = 0u; i < t->n_ids; ++i) {
        if (t->ids[i] == id) {
            return 1;
        }
    }
    return 0;
}

int64_t marv_can_now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

int64_t marv_can_mono_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

int64_t marv_can_mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

int marv_can_wait_readable(int fd, int64_t deadline_us)
{
    struct pollfd p;
    struct timespec ts, *tsp = NULL;
    int pr;
    if (deadline_us != MARV_CAN_FOREVER) {
        const int64_t left = deadline_us - marv_can_mono_us();
        if (left <= 0) {
            return 0;
        }
        ts.tv_sec = (time_t)(left / 1000000);
        ts.tv_nsec = (long)(left % 1000000) * 1000L;
        tsp = &ts;
    }
    p.fd = fd;
    p.events = POLLIN;
    p.revents = 0;
    pr = ppoll(&p, 1, tsp, NULL);
    if (pr < 0) {
        return errno == EINTR ? 0 : -1;
    }
    return pr > 0 ? 1 : 0;
}

void marv_can_sleep_us(long us)
{
    struct timespec ts;
    ts.tv_sec = us / 1000000;
    ts.tv_nsec = (us % 1000000) * 1000;
    nanosleep(&ts, NULL);
}

static void reset(marv_can_transport *t)
{
    memset(t, 0, sizeof *t);
    t->fd = -1;
    t->kind = MARV_CAN_NONE;
}

int marv_can_open(marv_can_transport *t, const char *spec, const marv_can_options *o)
{
    if (t == NULL) {
        return MARV_CAN_E_PARAM;
    }
    if (spec == NULL || spec[0] == '\0') {
        reset(t);
        return marv_can_fail(t, MARV_CAN_E_PARAM, "no CAN interface or serial device given");
    }
    if (strncmp(spec, "slcan:", 6) == 0) {
        return marv_can_open_slcan(t, spec + 6, o);
    }
    if (spec[0] == '/') {
        return marv_can_open_slcan(t, spec, o);
    }
    if (strncmp(spec, "socketcan:", 10) == 0) {
        return marv_can_open_socketcan(t, spec + 10, o);
    }
    if (strncmp(spec, "can:", 4) == 0) {
        return marv_can_open_socketcan(t, spec + 4, o);
    }
    return marv_can_open_socketcan(t, spec, o);
}

int marv_can_send(marv_can_transport *t, const marv_can_frame *f)
{
    if (t == NULL || f == NULL) {
        return MARV_CAN_E_PARAM;
    }
    if (f->len > 8u) {
        return marv_can_fail(t, MARV_CAN_E_PARAM, "send: DLC %u > 8", (unsigned)f->len);
    }
    if (f->id > 0x1FFFFFFFu) {
        return marv_can_fail(t, MARV_CAN_E_PARAM, "send: identifier 0x%X beyond 29 bits",
                             (unsigned)f->id);
    }
    switch (t->kind) {
    case MARV_CAN_SOCKETCAN:
        return marv_socketcan_send(t, f);
    case MARV_CAN_SLCAN:
        return marv_slcan_send(t, f);
    default:
        return marv_can_fail(t, MARV_CAN_E_NOTOPEN, "send: transport not open");
    }
}

int marv_can_recv(marv_can_transport *t, marv_can_msg *m, int timeout_ms)
{
    const int64_t deadline = timeout_ms < 0   ? MARV_CAN_FOREVER
                             : timeout_ms == 0 ? 0
                                               : marv_can_mono_us() + (int64_t)timeout_ms * 1000;
    return marv_can_recv_until(t, m, deadline);
}

int marv_can_recv_until(marv_can_transport *t, marv_can_msg *m, int64_t deadline_us)
{
    if (t == NULL || m == NULL) {
        return MARV_CAN_E_PARAM;
    }
    switch (t->kind) {
    case MARV_CAN_SOCKETCAN:
        return marv_socketcan_recv(t, m, deadline_us);
    case MARV_CAN_SLCAN:
        return marv_slcan_recv(t, m, deadline_us);
    default:
        return marv_can_fail(t, MARV_CAN_E_NOTOPEN, "recv: transport not open");
    }
}

int marv_can_link_up(marv_can_transport *t)
{
    if (t == NULL) {
        return MARV_CAN_E_PARAM;
    }
    switch (t->kind) {
    case MARV_CAN_SOCKETCAN:
        return marv_socketcan_link_up(t);
    case MARV_CAN_SLCAN:
        return t->fd >= 0 ? 1 : 0;
    default:
        return 0;
    }
}

void marv_can_close(marv_can_transport *t)
{
    if (t == NULL) {
        return;
    }
    switch (t->kind) {
    case MARV_CAN_SOCKETCAN:
        marv_socketcan_close(t);
        break;
    case MARV_CAN_SLCAN:
        marv_slcan_close(t);
        break;
    default:
        break;
    }
    t->kind = MARV_CAN_NONE;
    t->fd = -1;
}

int marv_can_fd(const marv_can_transport *t) { return (t != NULL) ? t->fd : -1; }

const char *marv_can_error(const marv_can_transport *t) { return (t != NULL) ? t->error : ""; }

const char *marv_can_status(const marv_can_transport *t) { return (t != NULL) ? t->status : ""; }

const marv_can_stats *marv_can_get_stats(const marv_can_transport *t)
{
    return (t != NULL) ? &t->stats : NULL;
}

const char *marv_can_strerror(int code)
{
    switch (code) {
    case 0:
        return "ok";
    case MARV_CAN_E_PARAM:
        return "invalid argument";
    case MARV_CAN_E_NOSUPPORT:
        return "no SocketCAN support in this kernel";
    case MARV_CAN_E_NODEV:
        return "no such device";
    case MARV_CAN_E_NOTCAN:
        return "not a CAN interface";
    case MARV_CAN_E_DOWN:
        return "interface down";
    case MARV_CAN_E_IO:
        return "I/O error";
    case MARV_CAN_E_NOBUFS:
        return "transmit queue full, frame dropped";
    case MARV_CAN_E_CLOSED:
        return "serial line closed";
    case MARV_CAN_E_TIMEOUT:
        return "serial write timed out";
    case MARV_CAN_E_PERM:
        return "permission denied";
    case MARV_CAN_E_NOTOPEN:
        return "transport not open";
    default:
        return "unknown error";
    }
}
