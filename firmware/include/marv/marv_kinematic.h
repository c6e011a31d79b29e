/**
 * @file marv_kinematic.h
 * @brief Kinematic (outer-loop) controller of the control point of the last trailer,
 *        eqs. (15)-(20) of Bertolani & Sarcinelli-Filho (2021), and the hand-down of its
 *        references to the tractor through the chain (eqs. 8-11).
 *
 * The last trailer is treated as a unicycle whose control point sits at distance b from its
 * axle midpoint, rotated by alpha from its heading:
 *     (xc, yc) = (x_N, y_N) + b (cos(alpha + psi_N), sin(alpha + psi_N)),
 * so with v_N = 0 its velocity is (eq. 7 with a = b)
 *     xc_dot = u_N cos psi_N - b w_N sin(alpha + psi_N),
 *     yc_dot = u_N sin psi_N + b w_N cos(alpha + psi_N).
 * The law (eqs. 16-20) inverts this map, so the commanded (u_N_ref, w_N_ref) make the control
 * point move with velocity exactly (Vx, Vy). For alpha = pi (backward motion, the paper's
 * rear point) xc_dot = u cos psi + b w sin psi, yc_dot = u sin psi - b w cos psi.
 * The map is singular for b cos(alpha) = 0; alpha within ~2.9 deg of +-90 deg
 * (|cos alpha| < MARV_KIN_MIN_COS_ALPHA) or b below MARV_KIN_MIN_B is rejected.
 *
 * Gains are part of the params because the gain adjustment (marv_gains.h) changes K1 each
 * step: the caller copies the current K1 into the params before calling marv_kin_law(), which
 * validates its params on every call.
 */
#ifndef MARV_KINEMATIC_H
#define MARV_KINEMATIC_H

#include "marv_chain.h"
#include "marv_types.h"

/** Smallest accepted |cos(alpha)| (alpha within ~2.87 deg of +-90 deg is singular). */
#define MARV_KIN_MIN_COS_ALPHA MARV_R(0.05)
/** Smallest accepted b (m). */
#define MARV_KIN_MIN_B MARV_R(0.001)

/** @name Error codes of marv_kinematic (range -300..-319)
 *  @{ */
#define MARV_KIN_E_K1 (-301)             /**< K1 non-finite or <= 0 */
#define MARV_KIN_E_K2 (-302)             /**< K2 non-finite or <= 0 */
#define MARV_KIN_E_B (-303)              /**< b non-finite or < MARV_KIN_MIN_B */
#define MARV_KIN_E_ALPHA (-304)          /**< alpha non-finite */
#define MARV_KIN_E_ALPHA_SINGULAR (-305) /**< |cos(alpha)| < MARV_KIN_MIN_COS_ALPHA (b cos(alpha) ~ 0) */
/** @} */

/** Parameters of the kinematic law. */
typedef struct marv_kin_params {
    marv_real K1;    /**< saturation gain of eqs. (16)-(17), m/s, > 0 (paper: 0.8) */
    marv_real K2;    /**< slope gain of eqs. (16)-(17), 1/m, > 0 (paper: 0.8) */
    marv_real b;     /**< axle-to-control-point distance, m (paper: 0.20) */
    marv_real alpha; /**< control-point direction w.r.t. the heading, rad (backward: pi) */
} marv_kin_params;

/** Inputs of one step of the law. */
typedef struct marv_kin_input {
    marv_real xc;     /**< control point, m */
    marv_real yc;
    marv_real psi_N;  /**< heading of the last trailer, rad */
    marv_real xd;     /**< desired point, m */
    marv_real yd;
    marv_real xd_dot; /**< desired point velocity, m/s */
    marv_real yd_dot;
} marv_kin_input;

/** Outputs of one step: references of the last trailer plus the terms, for logging. */
typedef struct marv_kin_output {
    marv_real u_N_ref; /**< eq. (19), m/s */
    marv_real w_N_ref; /**< eq. (20), rad/s */
    marv_real Vx;      /**< eq. (16), m/s */
    marv_real Vy;      /**< eq. (17), m/s */
    marv_real Vpsi;    /**< eq. (18), rad/s */
} marv_kin_output;

/**
 * Paper values: K1 = K2 = 0.8, b = 0.20 m, alpha = pi.
 * @return MARV_OK, or MARV_E_NULL.
 */
int marv_kin_default_params(marv_kin_params *p);

/**
 * @return MARV_OK, MARV_E_NULL or the first failing code in the order K1, K2, b, alpha
 *         (MARV_KIN_E_ALPHA, then MARV_KIN_E_ALPHA_SINGULAR).
 */
int marv_kin_validate(const marv_kin_params *p);

/**
 * One step of the kinematic law:
 *   Vx = xd_dot + K1 tanh(K2 (xd - xc))                         eq. (16)
 *   Vy = yd_dot + K1 tanh(K2 (yd - yc))                         eq. (17)
 *   Vpsi = (-Vx sin psi_N + Vy cos psi_N) / (b cos alpha)       eq. (18)
 *   u_N_ref = Vx cos psi_N + Vy sin psi_N + Vpsi b sin alpha    eq. (19)
 *   w_N_ref = Vpsi                                              eq. (20)
 * @return MARV_OK, MARV_E_NULL, a MARV_KIN_E_* code or MARV_E_NONFINITE (inputs or
 *         result); on any error every output field is 0 (stop).
 */
int marv_kin_law(const marv_kin_params *p, const marv_kin_input *in, marv_kin_output *out);

/**
 * Hand the last trailer's references down the chain with the backward transmission
 * (eqs. 8-11, marv_chain_vel_backward()) to get the tractor's kinematic references
 * (u0_ref^k, w0_ref^k).
 * @param gamma  articulation angles, gamma[1..N] (gamma[0] ignored)
 * @param all    optional (may be NULL): references of every element
 * @return MARV_OK, MARV_E_NULL, a chain validation code or MARV_E_NONFINITE; on error the
 *         outputs are 0.
 */
int marv_kin_to_tractor(const marv_chain_params *chain, const marv_real gamma[],
                        marv_real u_N_ref, marv_real w_N_ref, marv_real *u0_ref,
                        marv_real *w0_ref, marv_chain_vel *all);

#endif /* MARV_KINEMATIC_H */
