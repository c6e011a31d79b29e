/**
 * @file marv_controller.h
 * @brief The complete marv controller: estimator, path tracking, kinematic controller (eqs 15-20),
 *        velocity transmission (eqs 8-11), dynamic compensator (eqs 21-25), gain adjustment
 *        (eqs 26-28) and supervisor, stepped at the control rate (10 Hz in the paper).
 *
 * Usage: fill a marv_controller_config (marv_controller_default_config() gives the paper's
 * values), set its path, call marv_controller_init() with the known start pose, then once per
 * control period call marv_controller_step() with the newest sensor data. The caller owns all
 * state; nothing is allocated; the same inputs always give the same outputs.
 *
 * One control step, in order:
 *  1. the estimator takes the wheel ticks and hitch counts (or, with `ideal` inputs, the exact
 *     state) and gives the tractor pose, u0, omega0, gamma_i and the heading rates psi_dot_i;
 *  2. the hitch residuals are updated with a new hitch sample: for each hitch i, the change
 *     of the measured gamma_i since the last sample minus the change the chain's kinematics
 *     give for the measured tractor velocities over the interval (gamma_i' = w_{i-1} - w_i,
 *     eqs 8-11 forward, at the interval's mean angles), summed with a forgetting factor of
 *     1 - dt / 1 s; a gap of more than 0.5 s between samples restarts them. A stuck or
 *     slipping encoder makes them grow while the wheels turn the chain; model errors
 *     (lengths, hitch offsets, noise) keep them small. Encoder inputs only (the velocities
 *     are then the mean over the interval; ideal inputs give no residual);
 *     the supervisor checks stale/non-finite/out-of-range inputs, the jackknife guard and the
 *     residuals;
 *  3. in FOLLOWING: the chain model gives the control point (x_c, y_c) and psi_N (eqs 1-6);
 *     the path tracker gives the closest path point (x_d, y_d) and the unit tangent T;
 *     the desired point velocity is speed * T (T the unit tangent towards increasing path
 *     parameter: speed > 0 makes the control point travel towards increasing parameter,
 *     speed < 0 towards decreasing parameter). `drive` says whether the vehicle reverses
 *     (alpha = pi: the control point b behind the last axle, leading) or drives forward
 *     (alpha = 0: the point b ahead of the last axle); with MARV_DRIVE_AUTO (0, the default)
 *     it comes from the sign of the speed: speed < 0 (the paper's -0.35 m/s) reverses,
 *     speed > 0 drives forward; at the end of an open path (polyline) that the motion leads
 *     to (the last waypoint with speed > 0, the first with speed < 0) the desired velocity is
 *     0 and the controller holds the end point;
 *  4. the gain adjustment (eqs 26-28) updates K1, ku, kw from the previous step's omega0ref
 *     (the kinematic reference by default, see marv_gain_input) and this step's heading rates;
 *  5. the kinematic law gives (u_N, omega_N)_ref, handed down the chain (eqs 8-11) to
 *     (u0, omega0)_ref^k; the dynamic compensator (eqs 21-25) turns it into the command
 *     (u0, omega0)_ref (or passes it through when `use_dynamic` is 0);
 *  6. the supervisor saturates the command and it is converted to wheel speeds.
 *  In STOPPING the command is zero with the drive enabled; in FAULT/DONE/IDLE it is zero and
 *  disabled.
 *
 * Error codes: -600..-699, plus the codes of the module whose parameters are invalid.
 */
#ifndef MARV_CONTROLLER_H
#define MARV_CONTROLLER_H

#include <stdint.h>

#include "marv_best.h"
#include "marv_chain.h"
#include "marv_dynamic.h"
#include "marv_estimator.h"
#include "marv_gains.h"
#include "marv_kinematic.h"
#include "marv_path.h"
#include "marv_supervisor.h"
#include "marv_types.h"

#define MARV_CTRL_E_SPEED (-601)    /**< speed_mps not finite, zero, or |speed| > 2 m/s */
#define MARV_CTRL_E_PERIOD (-602)   /**< period_ms is 0 or differs from the dynamic/supervisor dt */
#define MARV_CTRL_E_PATH (-603)     /**< the path is not initialised */
#define MARV_CTRL_E_N (-604)        /**< trailer counts of chain, estimator and gains differ */
#define MARV_CTRL_E_START (-605)    /**< start pose not finite */
#define MARV_CTRL_E_NOT_INIT (-606) /**< step before a successful init */
#define MARV_CTRL_E_USE_DYN (-607)  /**< use_dynamic neither 0 nor 1 */
#define MARV_CTRL_E_GAIN_INPUT (-608) /**< gain_input not a marv_gain_input */
#define MARV_CTRL_E_DRIVE (-609)    /**< drive not a marv_drive */

/** Drive direction of the vehicle: which way the tractor moves while it follows the path. */
typedef enum {
    /** from the sign of speed_mps: < 0 reverses, > 0 drives forward (what code that only sets
     *  the speed gets, and the default) */
    MARV_DRIVE_AUTO = 0,
    /** the tractor pushes the trailers backwards: alpha = pi, the control point b behind the
     *  last axle; the sign of speed_mps only gives the direction along the path */
    MARV_DRIVE_REVERSE = 1,
    /** the tractor pulls the trailers: alpha = 0, the control point b ahead of the last axle;
     *  the sign of speed_mps only gives the direction along the path */
    MARV_DRIVE_FORWARD = 2
} marv_drive;

/** The outer-loop law. */
typedef enum {
    MARV_LAW_PAPER = 0, /**< the paper's point law, eqs. (15)-(20) (methods fixed, paper, ...) */
    MARV_LAW_BEST = 1   /**< the method `best` (marv_best.h): path following in reverse with a
                             margin schedule and forward recovery */
} marv_law;

#define MARV_CTRL_E_LAW (-610) /**< law not a marv_law */

/** Which omega0ref feeds the gain adjustment, eqs (26)-(28) (the paper does not say). */
typedef enum {
    /** omega0ref^k, the kinematic reference handed to the tractor by eqs (8)-(11) (default):
     *  the rotation the manoeuvre demands, free of the compensator's derivative spikes */
    MARV_GAIN_INPUT_KINEMATIC = 0,
    /** omega0ref, the final command after the dynamic compensator (eq 21) and saturation */
    MARV_GAIN_INPUT_COMMAND = 1
} marv_gain_input;

typedef struct {
    marv_chain_params chain;
    marv_path path;                   /**< initialised with one of marv_path_init_*() */
    marv_path_tracker_config tracker;
    marv_real speed_mps;              /**< signed speed of the control point along the path:
                                           + towards increasing parameter (the paper: -0.35) */
    marv_drive drive;                 /**< reverse / forward; AUTO (0): from the sign of speed */
    marv_dyn_params dyn;              /**< dyn.dt must equal period_ms / 1000 */
    int use_dynamic;                  /**< 1: dynamic compensator on (paper); 0: off */
    marv_gains_params gains;          /**< nominal K1, K2, ku, kw and the adjustment method */
    marv_gain_input gain_input;       /**< which omega0ref feeds eqs (26)-(28) */
    marv_law law;                     /**< the outer-loop law (default PAPER) */
    marv_best_params best;            /**< its parameters when law is BEST */
    marv_supervisor_params sup;       /**< sup.period_ms must equal period_ms */
    marv_estimator_params est;
    uint32_t period_ms;               /**< control period (paper: 100 ms) */
} marv_controller_config;

/** One step's sensor data. Set `ideal` to give the exact state instead of encoder readings. */
typedef struct {
    int have_wheel;                   /**< new wheel odometry in this step */
    uint32_t wheel_time_ms;           /**< its time stamp */
    uint32_t left_ticks;              /**< cumulative encoder counters (wrap-around allowed) */
    uint32_t right_ticks;             /**< cumulative encoder counters (wrap-around allowed) */
    int have_hitch;                   /**< new hitch angles in this step */
    uint32_t hitch_time_ms;
    uint32_t hitch_counts[MARV_MAX_TRAILERS + 1]; /**< absolute counts, [1..N]; [0] ignored */
    int ideal;                        /**< 1: use the exact state below, encoders ignored */
    marv_real x0;                     /**< ideal: tractor pose */
    marv_real y0;                     /**< ideal: tractor pose */
    marv_real psi0;                   /**< ideal: tractor pose */
    marv_real u0;                     /**< ideal: tractor velocities */
    marv_real w0;                     /**< ideal: tractor velocities */
    marv_real gamma[MARV_MAX_TRAILERS + 1]; /**< ideal: hitch angles [1..N] */
} marv_controller_inputs;

typedef struct {
    marv_mode mode;
    uint32_t faults;                  /**< latched fault bits (MARV_FAULT_*) */
    int enable;                       /**< drive enabled */
    marv_real v_left_mps;             /**< wheel speed set-points */
    marv_real v_right_mps;            /**< wheel speed set-points */
    marv_real u0_cmd;                 /**< command after the dynamic compensator and saturation */
    marv_real w0_cmd;                 /**< command after the dynamic compensator and saturation */
    int saturated;                    /**< 1 when the saturation limited the command */
    marv_real u0_ref_k;               /**< kinematic reference handed to the tractor, eqs 8-11 */
    marv_real w0_ref_k;               /**< kinematic reference handed to the tractor, eqs 8-11 */
    marv_real uN_ref;                 /**< kinematic law at the last trailer, eqs 19-20 */
    marv_real wN_ref;                 /**< kinematic law at the last trailer, eqs 19-20 */
    marv_gain_set gains;              /**< gains used in this step */
    int gains_active;                 /**< 1 when the adjustment condition held */
    int best_mode;                    /**< law BEST: marv_best_mode (0 reverse, 1 forward) */
    marv_real best_margin;            /**< law BEST: margin to jackknife, rad */
    marv_real best_speed_scale;       /**< law BEST: v / |speed| */
    marv_real best_heading_error;     /**< law BEST: the path-following heading error, rad */
    marv_real xc;                     /**< control point */
    marv_real yc;                     /**< control point */
    marv_real xd;                     /**< closest path point (desired point) */
    marv_real yd;                     /**< closest path point (desired point) */
    marv_real path_t;                 /**< its path parameter */
    marv_real cross_track_m;          /**< signed cross-track error (left of the tangent +) */
    marv_real progress_m;             /**< arc length travelled by the closest point */
    marv_est_state est;               /**< the estimate used in this step */
} marv_controller_outputs;

typedef struct {
    marv_controller_config cfg;
    marv_estimator est;
    marv_path_tracker tracker;
    marv_dyn dyn;
    marv_gains gains;
    marv_supervisor sup;
    marv_kin_params kin;
    marv_real last_w0_cmd;            /**< the previous step's omega0ref for eqs (26)-(28) */
    marv_best best;                   /**< law BEST's state */
    int have_wheel;
    int have_hitch;
    uint32_t wheel_time_ms;
    uint32_t hitch_time_ms;
    uint32_t last_ticks[2];           /**< newest wheel counters (left, right) */
    uint32_t last_hitch[MARV_MAX_TRAILERS + 1]; /**< newest hitch counts [1..N] */
    int tracking;                     /**< 1 once the tracker was initialised */
    /* the hitch residuals (see marv_supervisor_inputs): the hitch angles of the last sample
     * they were updated with, its time, and the residuals */
    marv_real res_gamma[MARV_MAX_TRAILERS + 1];
    marv_real res[MARV_MAX_TRAILERS + 1];
    uint32_t res_ms;
    int res_have;
    int ready;
} marv_controller;

/** The paper's configuration (2 trailers, eq 13, K1=K2=0.8, ku=kw=4, 100 ms, speed -0.35 m/s,
 *  drive AUTO (so reversing), method PAPER) with a lemniscate a = 2 m. Returns MARV_OK. */
int marv_controller_default_config(marv_controller_config *cfg);

/**
 * Validates the configuration (each module's own codes, then MARV_CTRL_E_*), initialises every
 * module, sets the estimator's start pose and leaves the supervisor in IDLE; call
 * marv_controller_start() to begin following. With encoder inputs, `init_ticks` and
 * `init_hitch` are the counters at the start pose; with ideal inputs pass NULL for both.
 */
int marv_controller_init(marv_controller *c, const marv_controller_config *cfg, uint32_t now_ms,
                         const marv_pose *tractor, const marv_real gamma[],
                         const uint32_t init_ticks[2], const uint32_t init_hitch[]);

/** IDLE -> FOLLOWING. */
int marv_controller_start(marv_controller *c);

/** Ends the mission: STOPPING (zero command) until standstill, then DONE. */
void marv_controller_request_stop(marv_controller *c);

/** Latches `faults` (non-zero MARV_FAULT_* bits) from outside the guards (the node, on what
 *  the drive reports): FAULT, zero and disabled commands from the next step on. */
void marv_controller_trip(marv_controller *c, uint32_t faults);

/**
 * One control step at time `now_ms`. Always fills `out` with a safe command (zero and disabled
 * on any error). Returns MARV_OK, or a negative code when the inputs were rejected (the
 * supervisor then latched a fault).
 */
int marv_controller_step(marv_controller *c, uint32_t now_ms, const marv_controller_inputs *in,
                         marv_controller_outputs *out);

#endif /* MARV_CONTROLLER_H */
