/**
 * @file realtime.h
 * @brief Linux port: run the calling process as a real-time task (SCHED_FIFO, locked memory).
 *
 * A 10 Hz controller on a general-purpose Linux wants its wake-ups not to queue behind other
 * work: `marv_linux_realtime(prio, ...)` puts the calling process into SCHED_FIFO at `prio`
 * (1..99) and locks its current and future pages in RAM (mlockall), so neither the scheduler
 * nor a page fault delays a control step. It needs root, CAP_SYS_NICE + CAP_IPC_LOCK, or an
 * rtprio/memlock limit (`ulimit -r`, /etc/security/limits.conf) that allows it.
 *
 * Returns 0, or a negative code with a readable message in err:
 *   MARV_RT_E_RANGE  prio outside 1..99 (and outside sched_get_priority_min/max);
 *   MARV_RT_E_SCHED  sched_setscheduler failed (errno's text, and what would permit it);
 *   MARV_RT_E_MLOCK  mlockall failed; the scheduling policy is restored to what it was.
 */
#ifndef MARV_LINUX_REALTIME_H
#define MARV_LINUX_REALTIME_H

#include <stddef.h>

#define MARV_RT_E_RANGE (-1)
#define MARV_RT_E_SCHED (-2)
#define MARV_RT_E_MLOCK (-3)

#define MARV_RT_PRIO_MIN 1
#define MARV_RT_PRIO_MAX 99

int marv_linux_realtime(int prio, char *err, size_t err_size);

#endif
