/**
 * @file marv_chain.h
 * @brief Geometry and velocity transmission of the articulated chain: a differential-drive
 *        tractor (element 0) pushing N passive off-axle trailers (elements 1..N).
 *
 * Reference: Bertolani & Sarcinelli-Filho (2021), eqs. (1)-(6) (geometry) and (8)-(11)
 * (velocity transmission), generalised here to N trailers.
 *
 * Conventions (docs/DEV_NOTES.md):
 *  - Element 0 is the tractor, 1..N the trailers, N the last one (which carries the control
 *    point).
 *  - `L[i]`, i = 1..N: hitch-to-axle length of trailer i (L1, L2 in the paper). `L[0]` unused.
 *  - `Lh[i]`, i = 0..N-1: off-axle offset from element i's axle midpoint back to the hitch of
 *    trailer i+1 (L0 and L1_0 in the paper).
 *  - `gamma[i]`, i = 1..N: articulation angle gamma_i = psi_{i-1} - psi_i (eqs. 5-6).
 *    Every `gamma` argument is an array of MARV_MAX_TRAILERS+1 entries indexed like the paper;
 *    `gamma[0]` is ignored.
 *  - u_i: linear velocity of element i along its heading (positive = forward of that element),
 *    w_i: its angular velocity (rad/s, counter-clockwise positive).
 *
 * On-axle hitches are rejected (design choice): with Lh[i-1] = 0 the backward transmission
 * eqs. (9)/(11) divide by zero (the tractor angular rate is undetermined by the trailer
 * motion), so marv_chain_validate() rejects any Lh below MARV_CHAIN_MIN_LENGTH with its own
 * code MARV_CHAIN_E_LH_ONAXLE(i), distinct from the code for a negative / non-finite Lh.
 * Every length must be at least MARV_CHAIN_MIN_LENGTH (1 mm), which also keeps every divisor of
 * this module far above MARV_EPS, and at most MARV_CHAIN_MAX_LENGTH (100 m).
 *
 * All functions validate the parameters they are given (cheap: O(N) comparisons) and return
 * the validation code on failure, so an out-of-range `n_trailers` can never index outside the
 * arrays. On any error, outputs are set to 0.
 */
#ifndef MARV_CHAIN_H
#define MARV_CHAIN_H

#include "marv_types.h"

#if MARV_MAX_TRAILERS < 1 || MARV_MAX_TRAILERS > 9
#error "marv_chain: MARV_MAX_TRAILERS must be in 1..9 (error-code layout)"
#endif

/** Smallest accepted length (m) for L, Lh, b, track and wheel radius. */
#define MARV_CHAIN_MIN_LENGTH MARV_R(0.001)
/** Largest accepted length (m) for the same: a chain of lengths far beyond any vehicle put its
 *  control point where float32 squares overflow (an 8.9e20-m trailer gave an infinite
 *  cross-track error: tests/fuzz, docs/fuzzing.md). */
#define MARV_CHAIN_MAX_LENGTH MARV_R(100.0)

/** @name Error codes of marv_chain (range -100..-199)
 *  Index-dependent codes: i is the array index of the offending entry.
 *  @{ */
#define MARV_CHAIN_E_N (-101)              /**< n_trailers outside 1..MARV_MAX_TRAILERS */
#define MARV_CHAIN_E_L(i) (-110 - (i))     /**< L[i] (i=1..N) non-finite, < MIN_LENGTH or > MAX_LENGTH: -111..-119 */
#define MARV_CHAIN_E_LH(i) (-120 - (i))    /**< Lh[i] (i=0..N-1) non-finite, negative or > MAX_LENGTH: -120..-128 */
#define MARV_CHAIN_E_LH_ONAXLE(i) (-130 - (i)) /**< 0 <= Lh[i] < MIN_LENGTH (on-axle hitch): -130..-138 */
#define MARV_CHAIN_E_B (-140)              /**< b non-finite, < MIN_LENGTH or > MAX_LENGTH */
#define MARV_CHAIN_E_TRACK (-141)          /**< track_m non-finite, < MIN_LENGTH or > MAX_LENGTH */
#define MARV_CHAIN_E_WHEEL (-142)          /**< wheel_radius_m non-finite, < MIN_LENGTH or > MAX_LENGTH */
/** @} */

/** Physical parameters of the chain. */
typedef struct marv_chain_params {
    int n_trailers;                          /**< N, 1..MARV_MAX_TRAILERS (paper: 2) */
    marv_real L[MARV_MAX_TRAILERS + 1];      /**< L[i], i=1..N, hitch-to-axle of trailer i (m); L[0] unused */
    marv_real Lh[MARV_MAX_TRAILERS];         /**< Lh[i], i=0..N-1, axle of element i to next hitch (m) */
    marv_real b;                             /**< last axle to control point distance (m) */
    marv_real track_m;                       /**< tractor wheel track (m) */
    marv_real wheel_radius_m;                /**< tractor wheel radius (m), informative */
} marv_chain_params;

/** Planar pose of one element: axle midpoint (x, y) in m and heading psi in rad. */
typedef struct marv_pose {
    marv_real x;
    marv_real y;
    marv_real psi;
} marv_pose;

/** Poses of the whole chain. */
typedef struct marv_chain_poses {
    marv_pose elem[MARV_MAX_TRAILERS + 1];   /**< element i = 0..N: axle midpoint and heading */
    marv_real hitch_x[MARV_MAX_TRAILERS + 1];/**< hitch of trailer i = 1..N; [0] is 0 */
    marv_real hitch_y[MARV_MAX_TRAILERS + 1];
    marv_real xc;                            /**< control point */
    marv_real yc;
} marv_chain_poses;

/** Velocities of all elements: u[i] (m/s) and w[i] (rad/s), i = 0..N; entries > N are 0. */
typedef struct marv_chain_vel {
    marv_real u[MARV_MAX_TRAILERS + 1];
    marv_real w[MARV_MAX_TRAILERS + 1];
} marv_chain_vel;

/**
 * Fill @p p with the paper's chain and a Pioneer 3-DX tractor: N = 2, L0 = 0.30, L1 = 0.455,
 * L1_0 = 0.28, L2 = 0.455, b = 0.20 m, track 0.33 m, wheel radius 0.0975 m. Unused entries 0.
 * @return MARV_OK, or MARV_E_NULL.
 */
int marv_chain_default_params(marv_chain_params *p);

/**
 * Check every field of @p p (only entries used by n_trailers are checked).
 * @return MARV_OK, MARV_E_NULL or the first failing MARV_CHAIN_E_* code, checked in the order
 *         n_trailers, L[1..N], Lh[0..N-1], b, track_m, wheel_radius_m.
 */
int marv_chain_validate(const marv_chain_params *p);

/**
 * Poses of all elements from the tractor pose and the articulation angles.
 * psi_i = psi_{i-1} - gamma_i (eqs. 5-6, angles wrapped), hitch_i = axle_{i-1} - Lh[i-1] e_{i-1},
 * axle_i = hitch_i - L[i] e_i (eqs. 1-4 generalised), control point
 * (xc, yc) = axle_N + b (cos(alpha + psi_N), sin(alpha + psi_N)); alpha = pi gives the paper's
 * rear point, eqs. (3)-(4).
 * @return MARV_OK, MARV_E_NULL, a chain validation code, or MARV_E_NONFINITE.
 */
int marv_chain_poses_from_tractor(const marv_chain_params *p, const marv_pose *tractor,
                                  const marv_real gamma[], marv_real alpha,
                                  marv_chain_poses *out);

/**
 * Inverse of marv_chain_poses_from_tractor(): the tractor pose that puts the control point at
 * (xc, yc) with last-trailer heading psi_N and the given articulation angles.
 * @return MARV_OK, MARV_E_NULL, a chain validation code, or MARV_E_NONFINITE.
 */
int marv_chain_tractor_from_control(const marv_chain_params *p, marv_real xc, marv_real yc,
                                    marv_real psi_N, const marv_real gamma[], marv_real alpha,
                                    marv_pose *tractor);

/**
 * Backward velocity transmission, last trailer to tractor (eqs. 8-11 generalised), for
 * i = N..1:  u_{i-1} = u_i cos g_i + w_i L_i sin g_i;
 *            w_{i-1} = (u_i sin g_i - w_i L_i cos g_i) / Lh_{i-1}.
 * @param uN, wN  velocities of the last trailer; out->u[N] = uN, out->w[N] = wN.
 * @return MARV_OK, MARV_E_NULL, a chain validation code, or MARV_E_NONFINITE.
 */
int marv_chain_vel_backward(const marv_chain_params *p, const marv_real gamma[], marv_real uN,
                            marv_real wN, marv_chain_vel *out);

/**
 * Forward velocity transmission, tractor to trailers (the exact inverse of the backward one),
 * for i = 1..N:  u_i = u_{i-1} cos g_i + w_{i-1} Lh_{i-1} sin g_i;
 *                w_i = (u_{i-1} sin g_i - w_{i-1} Lh_{i-1} cos g_i) / L_i.
 * @return MARV_OK, MARV_E_NULL, a chain validation code, or MARV_E_NONFINITE.
 */
int marv_chain_vel_forward(const marv_chain_params *p, const marv_real gamma[], marv_real u0,
                           marv_real w0, marv_chain_vel *out);

/**
 * Differential drive: (u0, w0) to left/right wheel surface speeds (m/s):
 * v_left = u0 - w0 track/2, v_right = u0 + w0 track/2.
 * @return MARV_OK, MARV_E_NULL, a chain validation code, or MARV_E_NONFINITE.
 */
int marv_chain_diff_to_wheels(const marv_chain_params *p, marv_real u0, marv_real w0,
                              marv_real *v_left, marv_real *v_right);

/**
 * Differential drive inverse: u0 = (v_right + v_left)/2, w0 = (v_right - v_left)/track.
 * @return MARV_OK, MARV_E_NULL, a chain validation code, or MARV_E_NONFINITE.
 */
int marv_chain_diff_from_wheels(const marv_chain_params *p, marv_real v_left, marv_real v_right,
                                marv_real *u0, marv_real *w0);

#endif /* MARV_CHAIN_H */
