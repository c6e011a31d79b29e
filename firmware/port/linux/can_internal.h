/* Private interface between the transport front end and its two back-ends. */
#ifndef MARV_LINUX_CAN_INTERNAL_H
#define MARV_LINUX_CAN_INTERNAL_H

#include "marv_linux/can_transport.h"

/* printf-like message into t->error; returns code. */
int marv_can_fail(marv_can_transport *t, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Copy the filter / options into t (shared by both back-ends). */
int marv_can_apply_options(marv_can_transport *t, const marv_can_options *o);
/* Identifier passes the software filter. */
int marv_can_id_wanted(const marv_can_transport *t, uint32_t id, uint32_t flags);
/* Monotonic milliseconds, for deadlines. */
int64_t marv_can_mono_ms(void);
/* Sleep us microseconds (interrupted sleeps just return). */
void marv_can_sleep_us(long us);
/* Wait until fd is readable or CLOCK_MONOTONIC reaches deadline_us (marv_can_mono_us();
 * MARV_CAN_FOREVER: no limit; a deadline already past: do not wait). ppoll(), so the wait
 * ends at the microsecond asked, not at the next whole millisecond. Returns 1 readable (or
 * hung up / error pending: the next read tells), 0 nothing (time out, or interrupted by a
 * signal), -1 ppoll() failed (errno kept). */
int marv_can_wait_readable(int fd, int64_t deadline_us);

int marv_socketcan_send(marv_can_transport *t, const marv_can_frame *f);
int marv_socketcan_recv(marv_can_transport *t, marv_can_msg *m, int64_t deadline_us);
int marv_socketcan_link_up(marv_can_transport *t);
void marv_socketcan_close(marv_can_transport *t);

int marv_slcan_send(marv_can_transport *t, const marv_can_frame *f);
int marv_slcan_recv(marv_can_transport *t, marv_can_msg *m, int64_t deadline_us);
void marv_slcan_close(marv_can_transport *t);

#endif
