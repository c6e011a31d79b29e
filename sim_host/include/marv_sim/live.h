/**
 * @file live.h
 * @brief Live mode: the plant in real time on a CAN bus (SocketCAN or SLCAN), as the robot's
 *        motor drive and hitch encoders, publishing its state over LCM. See docs/bus.md.
 */
#ifndef MARV_SIM_LIVE_H
#define MARV_SIM_LIVE_H

#include <stdio.h>

#include "marv_sim/batch.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MARV_SIM_LIVE_E_BUS (-1301)           /**< the bus failed during the run */
#define MARV_SIM_LIVE_E_LCM (-1302)           /**< no LCM provider for the URL */
#define MARV_SIM_LIVE_E_NO_CONTROLLER (-1303) /**< no valid command within the start-up time */
#define MARV_SIM_LIVE_E_BUS_OPEN (-1304)      /**< the bus named cannot be opened (missing,
                                                    down, not CAN, no CAN in the kernel) */

typedef struct {
    const char *bus;          /**< "vcan0", "can:IF", "slcan:/dev/ttyX"; NULL with pty_fd */
    int pty_fd;               /**< >= 0: SLCAN on this descriptor (a pty master) */
    const char *lcm_url;      /**< NULL: $LCM_DEFAULT_URL or LCM's default (udpm, ttl=0) */
    double duration_s;        /**< > 0: overrides the scenario's duration */
    int sensor_period_ms;     /**< WHEEL_ODOM and HITCH period (default 20 ms = 50 Hz) */
    int state_period_ms;      /**< MARV_STATE period (default 20 ms) */
    int tick_ms;              /**< plant step (default 5 ms, RK4 inside at the scenario's dt) */
    double startup_timeout_s; /**< wait this long for the first command (default 10 s) */
    FILE *stats_out;          /**< where to print the bus statistics as JSON (NULL: nowhere) */
    int stall_every_ms;       /**< fault injection, 0 = off: every stall_every_ms the sensor */
    int stall_ms;             /**< frames are held back for stall_ms, then sent in one burst
                                   (a stalled drive, bus or USB adapter); stall < every */
    int pause_every_ms;       /**< fault injection, 0 = off: every pause_every_ms the whole */
    int pause_ms;             /**< simulator process stops for pause_ms (not scheduled), the
                                   first pause_every_ms after the run's start (the first
                                   command); the plant then catches up tick by tick;
                                   pause < every. Other faults: the scenario's `faults`. */
} marv_sim_live_options;

void marv_sim_live_default_options(marv_sim_live_options *o);

/** Runs the scenario live until its duration, a jackknife, or SIGINT/SIGTERM. */
int marv_sim_live_run(const marv_sim_scenario *sc, const marv_sim_live_options *opt,
                      marv_sim_result *res, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif

#endif /* MARV_SIM_LIVE_H */
