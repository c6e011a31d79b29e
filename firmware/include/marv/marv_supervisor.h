/**
 * @file marv_supervisor.h
 * @brief Supervisor of the marv controller: mode state machine, safety guards, command saturation.
 *
 * Modes (marv_mode):
 *   IDLE      -> FOLLOWING  on marv_supervisor_start()
 *   FOLLOWING -> STOPPING   on a stop request (end of mission, external stop)
 *   IDLE      -> DONE       on a stop request before the start
 *   STOPPING  -> DONE       once the measured tractor velocities are below the standstill limits
 *   any       -> FAULT      on a guard trip; FAULT is latched until marv_supervisor_reset().
 * In every mode but FOLLOWING the wheel command is zero; in FAULT and DONE it is also disabled.
 *
 * Guards checked by marv_supervisor_check() at every control step:
 *  - jackknife: |gamma_i| >= jackknife_limit, or the prediction |gamma_i + gamma_dot_i * horizon|
 *    >= jackknife_limit (the hitch is about to cross the limit within `predict_horizon_s`);
 *  - stale inputs: a sensor whose newest sample is older than `stale_periods` control periods;
 *  - non-finite inputs and out-of-range inputs (|u0| or |w0| beyond the plausibility limits);
 *  - implausible hitch angles: |hitch_residual_i| >= hitch_residual_rad (an encoder that
 *    sticks or slips while the wheels turn the chain: MARV_FAULT_HITCH_IMPLAUSIBLE).
 *
 * Command saturation (marv_supervisor_saturate()): with MARV_SAT_CURVATURE the pair (u0, w0) is
 * scaled by one common factor so that |u0| <= u_max and |w0| <= w_max while the commanded
 * curvature w0/u0 is kept; with MARV_SAT_OFF the commands pass (bounded only at the
 * plausibility limits) and the drive clamps each velocity on its own (which changes the
 * curvature). The reproduction measures both.
 *
 * Error codes of marv_supervisor_init(): -500..-599.
 */
#ifndef MARV_SUPERVISOR_H
#define MARV_SUPERVISOR_H

#include <stdint.h>

#include "marv_types.h"

typedef enum {
    MARV_MODE_IDLE = 0,
    MARV_MODE_FOLLOWING = 1,
    MARV_MODE_STOPPING = 2,
    MARV_MODE_DONE = 3,
    MARV_MODE_FAULT = 4
} marv_mode;

/** Fault bits (may combine). */
#define MARV_FAULT_NONE 0u
#define MARV_FAULT_JACKKNIFE 0x0001u           /**< |gamma_i| at or beyond the limit */
#define MARV_FAULT_JACKKNIFE_PREDICTED 0x0002u /**< |gamma_i| about to cross the limit */
#define MARV_FAULT_STALE_WHEEL 0x0004u         /**< wheel odometry older than the timeout */
#define MARV_FAULT_STALE_HITCH 0x0008u         /**< hitch angles older than the timeout */
#define MARV_FAULT_NONFINITE 0x0010u           /**< a NaN/Inf input */
#define MARV_FAULT_RANGE 0x0020u               /**< an input outside its plausible range */
#define MARV_FAULT_ESTIMATOR 0x0040u           /**< the estimator rejected its input */
#define MARV_FAULT_INTERNAL 0x0080u            /**< a computed command was not finite */
/* Latched by the controller node (marv_node.h) from what the drive reports, not by a guard: */
#define MARV_FAULT_DRIVE_TIMEOUT 0x0100u       /**< the drive stopped on its own (command
                                                    timeout) for 150 ms while commanded */
#define MARV_FAULT_HITCH_IMPLAUSIBLE 0x0400u  /**< a hitch angle that does not move as the
                                                    wheels say it must (a stuck encoder) */
#define MARV_FAULT_INTERRUPTED 0x0200u         /**< the drive reported a command timeout
                                                    before the start: a run interrupted (a
                                                    controller that died); needs an operator */

typedef enum {
    MARV_SAT_CURVATURE = 0, /**< scale u0 and w0 together, keeping the curvature (default) */
    MARV_SAT_OFF = 1        /**< no saturation in the controller; the drive clamps each velocity */
} marv_saturation_mode;

typedef struct {
    marv_real jackknife_limit_rad; /**< |gamma| limit, default 90 deg; in (0, pi] */
    marv_real predict_horizon_s;   /**< look-ahead of the jackknife prediction, >= 0 (0 = off) */
    uint32_t period_ms;            /**< control period, default 100 ms; > 0 */
    uint32_t stale_periods;        /**< an input older than this many periods is stale (>= 1) */
    marv_saturation_mode saturation;
    marv_real u_max_mps;           /**< command limit, default 0.75 m/s; > 0 */
    marv_real w_max_rps;           /**< command limit, default 100 deg/s; > 0 */
    marv_real u_plausible_mps;     /**< |measured u0| beyond this is out of range, default 2 m/s */
    marv_real w_plausible_rps;     /**< |measured w0| beyond this is out of range, default 6 rad/s */
    marv_real u_standstill_mps;    /**< STOPPING -> DONE below this |u0|, default 0.01 m/s */
    marv_real w_standstill_rps;    /**< STOPPING -> DONE below this |w0|, default 0.02 rad/s */
    marv_real hitch_residual_rad;  /**< |hitch residual| beyond this is implausible (a stuck
                                        or slipping encoder), default 0.15 rad; 0 = off */
} marv_supervisor_params;

#define MARV_SUP_E_JACKKNIFE_LIMIT (-501) /**< jackknife_limit_rad not in (0, pi] */
#define MARV_SUP_E_HORIZON (-502)         /**< predict_horizon_s negative or not finite */
#define MARV_SUP_E_PERIOD (-503)          /**< period_ms is 0 */
#define MARV_SUP_E_STALE (-504)           /**< stale_periods is 0, or period*stale >= 2^31 ms */
#define MARV_SUP_E_SATURATION (-505)      /**< unknown saturation mode */
#define MARV_SUP_E_U_MAX (-506)           /**< u_max_mps not > 0 */
#define MARV_SUP_E_W_MAX (-507)           /**< w_max_rps not > 0 */
#define MARV_SUP_E_PLAUSIBLE (-508)       /**< plausibility limits not > 0 */
#define MARV_SUP_E_STANDSTILL (-509)      /**< standstill limits not > 0 */
#define MARV_SUP_E_RESIDUAL (-510)        /**< hitch_residual_rad negative or not finite */

typedef struct {
    marv_supervisor_params p;
    marv_mode mode;
    uint32_t faults;        /**< latched fault bits (non-zero only in FAULT) */
    uint32_t rejected;      /**< number of steps whose inputs were rejected */
} marv_supervisor;

/** What the supervisor looks at in one step. Times in ms of the same clock as `now_ms`. */
typedef struct {
    int n_trailers;
    marv_real gamma[MARV_MAX_TRAILERS + 1];     /**< hitch angles gamma[1..N]; [0] ignored */
    marv_real gamma_dot[MARV_MAX_TRAILERS + 1]; /**< their rates gamma_dot[1..N], rad/s */
    marv_real u0;                           /**< measured tractor velocities */
    marv_real w0;                           /**< measured tractor velocities */
    uint32_t wheel_time_ms;                 /**< time of the newest wheel odometry sample */
    uint32_t hitch_time_ms;                 /**< time of the newest hitch sample */
    int have_wheel;                         /**< 0 until a first sample arrived */
    int have_hitch;                         /**< 0 until a first sample arrived */
    /** hitch residuals [1..N], rad: how far each measured hitch angle moved from what the
     *  chain's kinematics and the wheel odometry say it must have, forgotten with a time
     *  constant of about 1 s (marv_controller.h) */
    marv_real hitch_residual[MARV_MAX_TRAILERS + 1];
} marv_supervisor_inputs;

/** Fills the defaults listed in marv_supervisor_params. */
void marv_supervisor_default_params(marv_supervisor_params *p);

/** Validates `p` and puts the supervisor in IDLE. Returns MARV_OK or a MARV_SUP_E_* code. */
int marv_supervisor_init(marv_supervisor *s, const marv_supervisor_params *p);

/** IDLE -> FOLLOWING. Returns MARV_E_RANGE (and does nothing) in any other mode. */
int marv_supervisor_start(marv_supervisor *s);

/** FOLLOWING -> STOPPING, IDLE -> DONE. No effect in STOPPING, DONE, FAULT. */
void marv_supervisor_request_stop(marv_supervisor *s);

/** Back to IDLE, clearing latched faults (an operator action). */
void marv_supervisor_reset(marv_supervisor *s);

/** Latch `faults` (non-zero) and enter FAULT. */
void marv_supervisor_trip(marv_supervisor *s, uint32_t faults);

/**
 * Checks the guards at time `now_ms` and advances the state machine.
 * Returns the fault bits found in this step (0 when all is well). A non-zero result has already
 * latched FAULT (except while IDLE or DONE, where nothing moves and only stale/range checks are
 * skipped). STOPPING becomes DONE here when the tractor stands still.
 */
uint32_t marv_supervisor_check(marv_supervisor *s, uint32_t now_ms, const marv_supervisor_inputs *in);

/**
 * Saturates the command (u0, w0) in place according to the saturation mode. Non-finite inputs
 * give (0, 0). Returns 1 when the command was limited, else 0.
 */
int marv_supervisor_saturate(const marv_supervisor *s, marv_real *u0, marv_real *w0);

/** Non-zero when the wheels may move (mode FOLLOWING or STOPPING). */
int marv_supervisor_enabled(const marv_supervisor *s);

/** Non-zero in FOLLOWING only: the path-following command is applied. */
int marv_supervisor_following(const marv_supervisor *s);

/** Elapsed ms from `then` to `now`, correct across uint32 wrap-around. A `then` slightly after
 *  `now` (a sample time-stamped after the step's clock was read; any difference that is
 *  negative as a signed 32-bit number) counts as 0 elapsed, not as 49 days. */
static inline uint32_t marv_elapsed_ms(uint32_t now, uint32_t then)
{
    const uint32_t d = (uint32_t)(now - then);
    return (d > 0x7FFFFFFFu) ? 0u : d;
}

#endif /* MARV_SUPERVISOR_H */
