/**
 * @file marv_mission.h
 * @brief A mission: everything the robot needs to follow one path, as plain data, and its
 *        mapping to the controller's configuration and start pose.
 *
 * `marv_mission_params` holds only marv_real, integers and core enums (no pointers, no
 * strings), so that a firmware build can get it as a generated `const` initializer
 * (firmware/mission: `marv_mission_gen MISSION.json --out FILE.c`); on a host the mission
 * loader (firmware/mission, marv_mission_load_file() and marv_mission_to_params()) fills it
 * from a mission or scenario file (docs/mission.md).
 *
 * Units: SI and radians throughout (the file's degrees are converted by the loader).
 * Per-hitch arrays are indexed like gamma: entry i = 1..N is the hitch in front of trailer i,
 * entry 0 is unused (0).
 *
 * The start pose (`start`): the control point (x, y) is the point b BEHIND the last trailer's
 * axle, whatever the drive (the meaning of a scenario's `initial`), psi_N the last trailer's
 * heading (from its axle towards its hitch) and gamma_i = psi_{i-1} - psi_i.
 *
 * marv_mission_controller_config() maps a mission to a marv_controller_config:
 *  - chain geometry; path (marv_path_init_*); speed and drive; period_ms, sup.period_ms and
 *    dyn.dt = period_ms / 1000;
 *  - the compensator's model theta (dyn.theta1..6), nominal gains (gains.*, dyn.ku/kw) and the
 *    adjustment method with its unit/sign/update reading and gain_input;
 *  - supervisor: jackknife_limit_rad, saturation, u_max_mps / w_max_rps (a disabled limit, the
 *    file's null, becomes MARV_MISSION_NO_LIMIT: effectively none);
 *  - estimator: wheel radius and track from the chain, ticks per revolution, hitch resolution,
 *    hitch_sign[k] and the calibrated zero hitch_zero[k] = the count the encoder reads at
 *    gamma = 0: floor(offset / (2 pi) * counts + 0.5) modulo counts (e.g. 90 deg at 4096
 *    counts per revolution: 1024);
 *  - estimator.max_tick_step: twice the ticks of the fastest wheel (2 m/s) over one period,
 *    2 * 2 m/s * period / (2 pi r) * ticks_per_rev, within [1000, 1e9].
 *  Everything else keeps marv_controller_default_config()'s values.
 *
 * Error codes: -950..-999 (below), plus MARV_E_NULL and the codes of the module whose
 * parameters are invalid (chain, path, dynamic, gains, supervisor, estimator, controller).
 */
#ifndef MARV_MISSION_H
#define MARV_MISSION_H

#include <stdint.h>

#include "marv_chain.h"
#include "marv_controller.h"
#include "marv_gains.h"
#include "marv_path.h"
#include "marv_supervisor.h"
#include "marv_types.h"

/** Waypoints of a polyline mission (the path module's maximum). */
#define MARV_MISSION_MAX_POINTS MARV_PATH_MAX_POINTS

/** Largest |speed_mps| of a mission (the controller's limit). */
#define MARV_MISSION_SPEED_MAX MARV_R(2.0)
/** Longest control period, ms. */
#define MARV_MISSION_PERIOD_MAX_MS 10000u
/** Largest hitch encoder resolution, counts per revolution (2^24, the estimator's). */
#define MARV_MISSION_HITCH_RES_MAX 16777216u
/** The supervisor's u/w limit used for a disabled limit (effectively none). */
#define MARV_MISSION_NO_LIMIT MARV_R(100.0)

/** @name Error codes of marv_mission (range -950..-999)
 *  @{ */
#define MARV_MISSION_E_PATH_TYPE (-951)   /**< path.type not LEMNISCATE/CIRCLE/LINE/POLYLINE */
#define MARV_MISSION_E_POINTS (-952)      /**< polyline n_points not in 2..MARV_MISSION_MAX_POINTS */
#define MARV_MISSION_E_SPEED (-953)       /**< speed_mps non-finite, 0 or |speed| > 2 m/s */
#define MARV_MISSION_E_DRIVE (-954)       /**< drive not a marv_drive */
#define MARV_MISSION_E_DURATION (-955)    /**< duration_s non-finite or <= 0 */
#define MARV_MISSION_E_PERIOD (-956)      /**< period_ms 0 or > MARV_MISSION_PERIOD_MAX_MS */
#define MARV_MISSION_E_TICKS (-957)       /**< calib.wheel_ticks_per_rev is 0 */
#define MARV_MISSION_E_HITCH_RES (-958)   /**< calib.hitch_counts_per_rev not in 2..2^24 */
#define MARV_MISSION_E_HITCH_OFFSET (-959) /**< a calib.hitch_offset_rad[1..N] non-finite */
#define MARV_MISSION_E_HITCH_SIGN (-960)  /**< a calib.hitch_sign[1..N] neither +1 nor -1 */
#define MARV_MISSION_E_LIMIT_FLAG (-961)  /**< limits.u_enabled or w_enabled neither 0 nor 1 */
#define MARV_MISSION_E_START (-962)       /**< a start pose value (x, y, psi_N, gamma_1..N)
                                               non-finite, or |x| or |y| beyond
                                               MARV_PATH_MAX_EXTENT */
#define MARV_MISSION_E_CONFIG (-963)      /**< the configuration does not match the mission
                                               (another trailer count) */
/** @} */

/** The path of a mission (the parameters of marv_path_init_*). */
typedef struct marv_mission_path {
    marv_path_type type;                    /**< LEMNISCATE, CIRCLE, LINE or POLYLINE */
    marv_real a_m;                          /**< lemniscate half-width */
    marv_real r_m;                          /**< circle radius (centred at the origin, CCW) */
    marv_real x0_m;                         /**< line: a point and the direction */
    marv_real y0_m;                         /**< line: a point and the direction */
    marv_real heading_rad;                  /**< line: a point and the direction */
    uint32_t n_points;                      /**< polyline: 2..MARV_MISSION_MAX_POINTS */
    marv_real x_m[MARV_MISSION_MAX_POINTS]; /**< polyline waypoints (unused entries 0) */
    marv_real y_m[MARV_MISSION_MAX_POINTS];
} marv_mission_path;

/** Sensor calibration (the encoders the robot has). */
typedef struct marv_mission_calib {
    uint32_t wheel_ticks_per_rev;           /**< wheel encoder ticks per wheel revolution */
    uint32_t hitch_counts_per_rev;          /**< hitch encoder counts per revolution, 2..2^24 */
    marv_real hitch_offset_rad[MARV_MAX_TRAILERS + 1]; /**< [1..N]: encoder angle at gamma = 0 */
    int32_t hitch_sign[MARV_MAX_TRAILERS + 1];         /**< [1..N]: +1 or -1 (counting direction) */
} marv_mission_calib;

/** Nominal gains and the adjustment method (eqs. 26-28, marv_gains.h). */
typedef struct marv_mission_gains {
    marv_real K1;
    marv_real K2;
    marv_real ku;
    marv_real kw;
    marv_real lambda_K1;
    marv_real lambda_ku;
    marv_real lambda_kw;
    marv_gains_method method;               /**< FIXED or PAPER */
    marv_gains_unit_mode unit;
    marv_gains_sign_mode sign;
    marv_gains_update_mode update;
    marv_gain_input input;                  /**< which omega0ref feeds eqs. 26-28 */
    marv_law law;                           /**< PAPER (fixed, paper, ...) or BEST ("best") */
    uint32_t best_disabled;                 /**< law BEST: parts switched off, MARV_BEST_OFF_*
                                                 (0: the method; the ablation's rows) */
} marv_mission_gains;

/** Command limits, saturation and the supervisor's jackknife guard. */
typedef struct marv_mission_limits {
    int32_t u_enabled;                      /**< 1: |u0| <= u_max_mps; 0: no limit */
    marv_real u_max_mps;
    int32_t w_enabled;                      /**< 1: |w0| <= w_max_rps; 0: no limit */
    marv_real w_max_rps;
    marv_saturation_mode saturation;        /**< OFF: only the drive clamps (file "drive") */
    marv_real jackknife_rad;                /**< the supervisor's |gamma| limit, (0, pi] */
} marv_mission_limits;

/** The start pose (see the file comment: the point b behind the last axle). */
typedef struct marv_mission_start {
    marv_real x_m;                          /**< control point */
    marv_real y_m;                          /**< control point */
    marv_real psi_N_rad;                    /**< heading of the last trailer */
    marv_real gamma_rad[MARV_MAX_TRAILERS + 1]; /**< [1..N] */
} marv_mission_start;

/** One mission (plain data; see the file comment). */
typedef struct marv_mission_params {
    marv_mission_path path;
    marv_real speed_mps;                    /**< + towards increasing path parameter */
    marv_drive drive;                       /**< AUTO: reversing when speed_mps < 0 */
    marv_real duration_s;                   /**< how long the mission runs */
    marv_chain_params chain;                /**< vehicle geometry (and wheel radius, track) */
    marv_real theta[6];                     /**< the compensator's model, eq. (13): theta1..6 */
    marv_mission_calib calib;
    marv_mission_gains gains;
    marv_mission_limits limits;
    uint32_t period_ms;                     /**< control period */
    marv_mission_start start;
} marv_mission_params;

/**
 * Checks the fields the controller's modules do not check themselves: path type and point
 * count, speed, drive, duration, period, calibration, limit flags and the start pose. The
 * rest (geometry, theta, gains, limits' values) is checked by the modules in
 * marv_mission_controller_config().
 * @return MARV_OK, MARV_E_NULL, or the first failing MARV_MISSION_E_* code in the order of the
 *         list above (MARV_CHAIN_E_N before the per-hitch checks when chain.n_trailers is
 *         outside 1..MARV_MAX_TRAILERS).
 */
int marv_mission_validate(const marv_mission_params *m);

/**
 * Fills @p cfg from @p m (see the file comment), then validates the result module by module.
 * @return MARV_OK; MARV_E_NULL; a MARV_MISSION_E_* code (marv_mission_validate()); the path
 *         module's code for an invalid path; the chain, dynamic, gains, supervisor or
 *         estimator code of an invalid parameter; MARV_CTRL_E_GAIN_INPUT for an invalid
 *         gains.input. On error @p cfg is left at
 *         marv_controller_default_config() with whatever was filled before the failure.
 */
int marv_mission_controller_config(const marv_mission_params *m, marv_controller_config *cfg);

/**
 * The start pose as the controller needs it: the tractor pose and gamma[1..N] (gamma[0] = 0)
 * of the chain whose point b behind the last axle is at (start.x_m, start.y_m) with heading
 * start.psi_N_rad (marv_chain_tractor_from_control() with alpha = pi, on cfg->chain).
 * @param gamma array of MARV_MAX_TRAILERS + 1 entries.
 * @return MARV_OK; MARV_E_NULL; MARV_MISSION_E_START; MARV_MISSION_E_CONFIG (cfg->chain has
 *         another trailer count than the mission); a chain code. On error the outputs are 0.
 */
int marv_mission_start_pose(const marv_mission_params *m, const marv_controller_config *cfg,
                            marv_pose *tractor, marv_real gamma[]);

#endif /* MARV_MISSION_H */
