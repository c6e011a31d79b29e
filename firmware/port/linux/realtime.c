/* Linux port: SCHED_FIFO + mlockall for the controller and the simulator (realtime.h). */
#define _GNU_SOURCE
#include "marv_linux/realtime.h"

#include <errno.h>
#include <sched.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>

static void set_err(char *err, size_t n, const char *what, int e, int prio)
{
    if (err == NULL || n == 0u) {
        return;
    }
    if (e == ENOMEM) {
        (void)snprintf(err, n, "%s (priority %d): %s; the locked-memory limit is too small: "
                               "raise it (ulimit -l unlimited, LimitMEMLOCK= in a systemd unit, "
                               "/etc/security/limits.conf) or give the program CAP_IPC_LOCK",
                       what, prio, strerror(e));
    } else if (e == EPERM) {
        (void)snprintf(err, n, "%s (priority %d): %s; run as root, or give the program "
                               "CAP_SYS_NICE and CAP_IPC_LOCK, or raise the rtprio and memlock "
                               "limits (ulimit -r, ulimit -l)", what, prio, strerror(e));
    } else {
        (void)snprintf(err, n, "%s (priority %d): %s", what, prio, strerror(e));
    }
}

int marv_linux_realtime(int prio, char *err, size_t err_size)
{
    struct sched_param sp, old_sp;
    int old_policy;
    const int lo = sched_get_priority_min(SCHED_FIFO);
    const int hi = sched_get_priority_max(SCHED_FIFO);
    if (prio < MARV_RT_PRIO_MIN || prio > MARV_RT_PRIO_MAX || (lo >= 0 && prio < lo) ||
        (hi >= 0 && prio > hi)) {
        if (err != NULL && err_size > 0u) {
            (void)snprintf(err, err_size, "real-time priority %d is outside %d..%d", prio,
                           MARV_RT_PRIO_MIN, MARV_RT_PRIO_MAX);
        }
        return MARV_RT_E_RANGE;
    }
    old_policy = sched_getscheduler(0);
    memset(&old_sp, 0, sizeof(old_sp));
    (void)sched_getparam(0, &old_sp);
    memset(&sp, 0, sizeof(sp));
    sp.sched_priority = prio;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        set_err(err, err_size, "cannot switch to SCHED_FIFO", errno, prio);
        return MARV_RT_E_SCHED;
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        const int e = errno;
        if (old_policy >= 0) {
            (void)sched_setscheduler(0, old_policy, &old_sp);
        }
        set_err(err, err_size, "cannot lock the process's memory (mlockall)", e, prio);
        return MARV_RT_E_MLOCK;
    }
    return 0;
}
