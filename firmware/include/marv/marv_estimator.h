/**
 * @file marv_estimator.h
 * @brief State estimator of the chain: wheel odometry of the tractor, hitch encoders of the
 *        trailers, velocities and heading rates.
 *
 * Inputs (tick mode, marv_estimator_update()):
 *  - two wheel encoders: cumulative raw tick counters of `counter_bits` bits (16 or 32 bits,
 *    any width 8..32 accepted), passed as uint32_t. Only the low `counter_bits` bits are used.
 *    The increment since the previous accepted update is the signed difference modulo
 *    2^counter_bits, so a counter wrapping forward (0xFFFF -> 0x0000) or backward works. It
 *    is unambiguous while |increment| < 2^(counter_bits-1); an increment whose magnitude
 *    exceeds `max_tick_step` is rejected as implausible (MARV_EST_E_TICK_JUMP, nothing
 *    updated; marv_estimator_resync_ticks() accepts new counter values without motion).
 *  - one absolute encoder per hitch, `hitch_resolution` counts per revolution:
 *        gamma_i = wrap(sign_i * (count_i - zero_i) * 2 pi / hitch_resolution)  in (-pi, pi],
 *    with gamma_i = psi_{i-1} - psi_i (positive counter-clockwise, docs/DEV_NOTES.md).
 *  - time: `now_ms`, a free-running uint32_t millisecond clock (differences modulo 2^32).
 *
 * Defaults (Pioneer 3-DX, marv_estimator_default_params()): wheel radius 0.0975 m (195 mm
 * wheels), track width 0.33 m, 76600 ticks per wheel revolution (500-line encoder x 4 for
 * quadrature x 38.3:1 gearbox; ~125 ticks/mm), 32-bit counters, max_tick_step 25000 ticks
 * per update (~0.2 m, i.e. 2 m/s at a 100 ms period), 2 hitches of 12-bit encoders (4096
 * counts/rev), zero offsets 0, signs +1.
 *
 * Odometry (exact arc integration, differential drive): with dl, dr the wheel travels
 *        ds = (dr + dl)/2,  dpsi = (dr - dl)/track_width,
 *        x += ds sinc(dpsi/2) cos(psi + dpsi/2),  y += ds sinc(dpsi/2) sin(psi + dpsi/2),
 *        psi += dpsi  (sinc(h) = sin(h)/h): exact for a constant-curvature motion.
 * Trailer headings: psi_i = wrap(psi_{i-1} - gamma_i), i = 1..N.
 * Fixed point (MARV_FIXED=1): the travel per tick (~8e-6 m) is below 1 LSB, so the wheel
 * travels, the turn dpsi and the position steps are exact integer ratios whose remainders are
 * carried from update to update (their sums stay exact within 1 LSB, no drift); hitch angles
 * and rates are exact ratios of the counts and of the integer milliseconds.
 *
 * Rates: with dt the time since the last update that had dt > 0,
 *        u0 = (sum of ds)/dt,  omega0 = psi0_dot = (sum of dpsi)/dt (unwrapped, from ticks),
 *        psi_dot_i = wrap(psi_i - psi_i(then))/dt for the trailers (finite difference of the
 *        heading, valid while a trailer turns less than pi per update).
 * No filtering is applied (the caller may low-pass). An update at the same millisecond as the
 * previous one (dt = 0) integrates the pose and keeps the previous velocities; its motion is
 * carried into the next rate computation. An update whose `now_ms` lies before the previous
 * update's (difference >= 2^31 ms) is rejected (MARV_EST_E_TIME).
 *
 * Ideal mode (the simulator's ideal sensor, marv_estimator_init_ideal() and
 * marv_estimator_set_ideal()): the pose and hitch angles are given exactly; the rates are still
 * finite differences: ds and dpsi of the step are recovered from the pose change by inverting
 * the arc formula above (dpsi = wrap(psi0 - psi0_prev), ds = chord . heading_mid / sinc(dpsi/2)),
 * then the same rate computation applies. The two modes are not meant to be mixed: a tick
 * update after ideal updates integrates from the last tick counters it saw.
 *
 * Indexing: element 0 = tractor, 1..N = trailers. Input arrays (hitch counts, ideal gammas)
 * and the per-hitch parameters have n_hitches entries, entry k being the hitch in front of
 * trailer k+1 (gamma_{k+1}). The state arrays are indexed by element: psi[0..N],
 * psi_dot[0..N], gamma[1..N] (gamma[0] = 0).
 *
 * Every failing call leaves the estimator unchanged (all inputs are checked before any
 * update), except a failing init, which leaves it uninitialised.
 *
 * Error codes: -400..-499 (below) plus MARV_E_NULL, MARV_E_NONFINITE (a NaN/Inf pose or
 * angle), MARV_E_RANGE (a hitch count >= hitch_resolution).
 */
#ifndef MARV_ESTIMATOR_H
#define MARV_ESTIMATOR_H

#include <stdint.h>

#include "marv_types.h"

#define MARV_EST_E_WHEEL_RADIUS (-401) /**< wheel_radius_m not finite or <= 0 */
#define MARV_EST_E_TRACK_WIDTH (-402)  /**< track_width_m not finite or <= 0 */
#define MARV_EST_E_TICKS_PER_REV (-403) /**< ticks_per_rev is 0 or >= 2^31 */
#define MARV_EST_E_COUNTER_BITS (-404) /**< counter_bits not in 8..32 */
#define MARV_EST_E_MAX_TICK_STEP (-405) /**< max_tick_step 0 or >= 2^(counter_bits-1) */
#define MARV_EST_E_N_HITCHES (-406)    /**< n_hitches not in 1..MARV_MAX_TRAILERS */
#define MARV_EST_E_HITCH_RES (-407)    /**< hitch_resolution not in 2..2^24 */
#define MARV_EST_E_HITCH_ZERO (-408)   /**< hitch_zero[k] >= hitch_resolution */
#define MARV_EST_E_HITCH_SIGN (-409)   /**< hitch_sign[k] neither +1 nor -1 */
#define MARV_EST_E_TIME (-410)         /**< now_ms earlier than the previous update */
#define MARV_EST_E_TICK_JUMP (-411)    /**< |tick increment| > max_tick_step */
#define MARV_EST_E_NOT_INIT (-412)     /**< estimator not initialised */

/** Parameters; start from marv_estimator_default_params(). */
typedef struct {
    marv_real wheel_radius_m; /**< [m], default 0.0975; > 0 */
    marv_real track_width_m;  /**< distance between the wheel contact points [m], default 0.33 */
    uint32_t ticks_per_rev;   /**< encoder ticks per wheel revolution, default 76600;
                                   1..2^31-1 */
    uint32_t counter_bits;    /**< width of the tick counters, default 32; 8..32 */
    uint32_t max_tick_step;   /**< plausibility limit of |tick increment| per update and
                                   wheel, default 25000; 1 .. 2^(counter_bits-1)-1 */
    uint32_t n_hitches;       /**< number of trailers N, default 2; 1..MARV_MAX_TRAILERS */
    uint32_t hitch_resolution; /**< hitch encoder counts per revolution, default 4096 */
    uint32_t hitch_zero[MARV_MAX_TRAILERS]; /**< count at gamma = 0, default 0; < resolution */
    int32_t hitch_sign[MARV_MAX_TRAILERS];  /**< +1 or -1 (counting direction), default +1 */
} marv_estimator_params;

/** The estimate (read it through marv_estimator_state()). */
typedef struct {
    marv_real x;                                 /**< tractor axle midpoint [m] */
    marv_real y;                                 /**< tractor axle midpoint [m] */
    marv_real psi[MARV_MAX_TRAILERS + 1];        /**< headings of elements 0..N [rad] */
    marv_real gamma[MARV_MAX_TRAILERS + 1];      /**< gamma[i] = psi[i-1] - psi[i] [rad] */
    marv_real psi_dot[MARV_MAX_TRAILERS + 1];    /**< heading rates; psi_dot[0] = omega0 */
    marv_real u0;                                /**< tractor linear velocity [m/s] */
    marv_real omega0;                            /**< tractor angular velocity [rad/s] */
    uint32_t n;                                  /**< number of trailers N */
    uint32_t stamp_ms;                           /**< now_ms of the last accepted update */
    uint32_t updates;                            /**< accepted updates since init */
} marv_est_state;

/** Estimator (caller-owned; the fields are private). */
typedef struct {
    marv_estimator_params prm;
    marv_est_state st;
    int initialised;
    uint32_t mask;         /* counter mask, 2^counter_bits - 1 */
#if MARV_FIXED
    marv_real circ_m;      /* wheel circumference [m] (the travel per tick is below 1 LSB) */
    uint32_t carry[5];     /* remainders of the odometry's ratios: left, right, turn, x, y */
#else
    marv_real m_per_tick;  /* wheel travel per tick [m] */
#endif
    uint32_t left;         /* masked tick counters of the last accepted update */
    uint32_t right;        /* masked tick counters of the last accepted update */
    uint32_t rate_ms;      /* time of the last rate computation */
    marv_real pend_ds;     /* travel since rate_ms [m] */
    marv_real pend_dpsi;   /* tractor rotation since rate_ms [rad] */
    marv_real psi_ref[MARV_MAX_TRAILERS + 1]; /* headings at rate_ms */
} marv_estimator;

/** Fill p with the Pioneer 3-DX defaults listed in the file comment. */
void marv_estimator_default_params(marv_estimator_params *p);

/**
 * Check the parameters only.
 * @return MARV_OK; MARV_E_NULL; MARV_EST_E_WHEEL_RADIUS .. MARV_EST_E_HITCH_SIGN (the first
 *         invalid field, in the order of the struct).
 */
int marv_estimator_check_params(const marv_estimator_params *p);

/**
 * Initialise (tick mode) at the known start pose with the current raw counters.
 * @param x0_m,y0_m,psi0_rad tractor pose at now_ms (psi0 is wrapped).
 * @param left_ticks,right_ticks current raw wheel counters (the odometry reference).
 * @param hitch_counts n_hitches current hitch counts, or NULL for an aligned chain (gamma = 0).
 * Velocities and rates start at 0.
 * @return MARV_OK; MARV_E_NULL (est or prm); a parameter code; MARV_E_NONFINITE (pose);
 *         MARV_E_RANGE (a hitch count >= resolution).
 */
int marv_estimator_init(marv_estimator *est, const marv_estimator_params *prm, uint32_t now_ms,
                        marv_real x0_m, marv_real y0_m, marv_real psi0_rad,
                        uint32_t left_ticks, uint32_t right_ticks,
                        const uint32_t *hitch_counts);

/**
 * Tick-mode update: dead-reckon the tractor, read the hitches, compute the rates.
 * @param hitch_counts n_hitches absolute hitch encoder counts (required).
 * @return MARV_OK; MARV_E_NULL; MARV_EST_E_NOT_INIT; MARV_EST_E_TIME; MARV_E_RANGE (a hitch
 *         count >= resolution); MARV_EST_E_TICK_JUMP. On error nothing is updated.
 */
int marv_estimator_update(marv_estimator *est, uint32_t now_ms, uint32_t left_ticks,
                          uint32_t right_ticks, const uint32_t *hitch_counts);

/**
 * Accept new raw wheel counters as the odometry reference without any motion (after a counter
 * reset or a rejected jump). The pose, time and rates are unchanged.
 * @return MARV_OK; MARV_E_NULL; MARV_EST_E_NOT_INIT.
 */
int marv_estimator_resync_ticks(marv_estimator *est, uint32_t left_ticks, uint32_t right_ticks);

/**
 * Initialise in ideal mode from an exact chain state (tick counters referenced to 0).
 * @param gamma_rad n_hitches exact hitch angles (wrapped), or NULL for an aligned chain.
 * @return as marv_estimator_init() (MARV_E_NONFINITE also for a gamma).
 */
int marv_estimator_init_ideal(marv_estimator *est, const marv_estimator_params *prm,
                              uint32_t now_ms, marv_real x_m, marv_real y_m, marv_real psi0_rad,
                              const marv_real *gamma_rad);

/**
 * Ideal-mode update: set the pose and hitch angles from exact values; rates by the same finite
 * differences as in tick mode (file comment).
 * @param gamma_rad n_hitches exact hitch angles [rad] (required; wrapped to (-pi, pi]).
 * @return MARV_OK; MARV_E_NULL; MARV_EST_E_NOT_INIT; MARV_EST_E_TIME; MARV_E_NONFINITE.
 */
int marv_estimator_set_ideal(marv_estimator *est, uint32_t now_ms, marv_real x_m, marv_real y_m,
                             marv_real psi0_rad, const marv_real *gamma_rad);

/** The current estimate, or NULL when est is NULL or not initialised. */
const marv_est_state *marv_estimator_state(const marv_estimator *est);

/**
 * Hitch angle of one raw count (the formula of the file comment).
 * @param k hitch index 0..n_hitches-1 (hitch in front of trailer k+1).
 * @return MARV_OK; MARV_E_NULL; MARV_EST_E_NOT_INIT; MARV_E_RANGE (k or count out of range).
 */
int marv_estimator_hitch_angle(const marv_estimator *est, uint32_t k, uint32_t count,
                               marv_real *gamma_rad);

#endif /* MARV_ESTIMATOR_H */
