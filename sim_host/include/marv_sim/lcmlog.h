/**
 * @file lcmlog.h
 * @brief Writes a batch run as an LCM log with the same channels and types as a live run
 *        (MARV_RUN_INFO once, MARV_STATE at the state rate, MARV_WHEEL_CMD and MARV_CTRL_STATUS
 *        at every control step). Event time stamps are the simulated time in microseconds.
 */
#ifndef MARV_SIM_LCMLOG_H
#define MARV_SIM_LCMLOG_H

#include "marv_sim/batch.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct marv_sim_lcmlog marv_sim_lcmlog;

/** Opens `path` for writing. Returns NULL (and a message in err) on failure. */
marv_sim_lcmlog *marv_sim_lcmlog_open(const char *path, char *err, size_t errlen);

/** Fills an observer that writes into `log` (state at 50 Hz). */
void marv_sim_lcmlog_observer(marv_sim_lcmlog *log, marv_sim_observer *obs);

/** Number of write errors so far (0 when all went well). */
unsigned marv_sim_lcmlog_errors(const marv_sim_lcmlog *log);

/** Closes the file. Returns the number of events written, or -1 after write errors. */
long marv_sim_lcmlog_close(marv_sim_lcmlog *log);

#ifdef __cplusplus
}
#endif

#endif /* MARV_SIM_LCMLOG_H */
